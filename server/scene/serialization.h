// Scene files: human-readable JSON with a format version (DESIGN.md "Contracts").
//
//   { "format": "dfm-scene", "version": 1, "next_id": 9,
//     "name_counters": { "sphere": 2 },
//     "render": { "max_steps": 256, ... },
//     "root": { "id": 1, "kind": "root", "name": "Scene", "children": [
//       { "id": 2, "kind": "distance_field", "name": "Distance Field", "children": [
//         { "id": 4, "kind": "sphere", "name": "Sphere 1",
//           "params": { "radius": 1.5, "color": [0.85, 0.25, 0.2] } } ] },
//       { "id": 3, "kind": "lighting", ... } ] } }
//
// Scalars are JSON numbers (bools true/false), vectors arrays; quaternions are
// [x, y, z, w]. Parameters missing from a node take their defaults; unknown ones are
// errors. Every float is written with enough digits to read back bit for bit.
#pragma once

#include <string>
#include <string_view>

#include "scene/graph.h"

namespace dfm::scene {

constexpr int kSceneFormatVersion = 1;

std::string save_scene_json(const SceneGraph& scene);

// Parses and validates a whole file; on success replaces *scene (its revision grows),
// on any error leaves *scene untouched and says what is wrong and where.
Status load_scene_json(std::string_view text, SceneGraph* scene);

// Parses a file into a fresh graph (validated), without touching any existing scene.
Result<SceneGraph> parse_scene_json(std::string_view text);

}  // namespace dfm::scene
