// Scene files: human-readable JSON with a format version (DESIGN.md "Contracts").
//
//   { "format": "dfm-scene", "version": 2, "next_id": 9, "next_asset_id": 2,
//     "name_counters": { "sphere": 2 },
//     "render": { "max_steps": 256, ... },
//     "root": { "id": 1, "kind": "root", "name": "Scene", "children": [
//       { "id": 2, "kind": "distance_field", "name": "Distance Field", "children": [
//         { "id": 4, "kind": "sphere", "name": "Sphere 1",
//           "params": { "radius": 1.5, "color": [0.85, 0.25, 0.2] } } ] },
//       { "id": 3, "kind": "lighting", ... } ] },
//     "assets": [
//       { "id": 1, "name": "Bunny", "kind": "grid", "size": [64, 62, 50],
//         "origin": [-1, 0, -0.8], "spacing": 0.03125, "data": "AACAPwAAAEA..." } ] }
//
// Assets (version 2): "size" is the samples per axis, "origin" the position of sample
// (0, 0, 0), "spacing" the distance between neighbouring samples, and "data" the samples,
// x fastest, then y, then z, as little-endian IEEE float32 in base64 (RFC 4648, standard
// alphabet, with padding): 4 * x * y * z bytes, bit for bit. Damaged base64, a length
// that does not match "size", or a NaN or infinite sample make the file invalid.
// "next_asset_id" keeps asset ids unique across save and load, as "next_id" does nodes'.
// A file holds only the assets some node names (a distance_grid's "grid", a material's
// "image"): saving leaves the others out, and loading drops any an older file holds.
//
// Versions: 1 (no assets) and 2 are read; 2 is written. A version-1 file naming a field
// of version 2 is refused like any unknown field.
//
// Scalars are JSON numbers (bools true/false), vectors arrays; quaternions are
// [x, y, z, w]. Parameters missing from a node take their defaults; unknown ones are
// errors. Every float is written with enough digits to read back bit for bit.
#pragma once

#include <string>
#include <string_view>

#include "scene/graph.h"

namespace dfm::scene {

constexpr int kSceneFormatVersion = 2;         // written
constexpr int kOldestSceneFormatVersion = 1;  // the oldest still read

std::string save_scene_json(const SceneGraph& scene);

// Parses and validates a whole file; on success replaces *scene (its revision grows),
// on any error leaves *scene untouched and says what is wrong and where.
Status load_scene_json(std::string_view text, SceneGraph* scene);

// Parses a file into a fresh graph (validated), without touching any existing scene.
Result<SceneGraph> parse_scene_json(std::string_view text);

}  // namespace dfm::scene
