// The client's read-only copy of the server's scene, kept live by the SubscribeScene event
// stream (dfm.proto SceneEvent). The server stays authoritative: the mirror is replaced by
// every SNAPSHOT / SCENE_REPLACED and patched by the incremental events in between.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "dfm.pb.h"

namespace dfm::gui {

constexpr uint32_t kRootId = 1;
constexpr uint32_t kDistanceFieldId = 2;
constexpr uint32_t kLightingId = 3;

class SceneMirror {
 public:
  // Applies one event; returns false (and changes nothing) for an event that does not fit
  // (an incremental event before any snapshot), so the caller can resubscribe.
  bool apply(const v1::SceneEvent& event);
  void clear();

  bool has_snapshot() const { return has_snapshot_; }
  uint64_t revision() const { return revision_; }
  const v1::Node* find(uint32_t id) const;
  const std::vector<v1::Param>& render_settings() const { return render_settings_; }
  const std::string& undo_label() const { return undo_label_; }
  const std::string& redo_label() const { return redo_label_; }
  // The log of the latest COMPILE_FAILED event; cleared by the next topology change.
  const std::string& compile_error() const { return compile_error_; }

  // True when `ancestor` is `id` or above it.
  bool is_ancestor_or_self(uint32_t ancestor, uint32_t id) const;
  // The parameter `name` of node `id`, or nullptr.
  const v1::Param* param(uint32_t id, const std::string& name) const;
  // Sets a parameter locally (an optimistic echo of an edit in flight).
  void set_param_local(uint32_t id, const std::string& name, const std::vector<float>& value);

 private:
  void upsert(const v1::Node& node);
  void remove(uint32_t id);
  void replace(const v1::Scene& scene);

  bool has_snapshot_ = false;
  uint64_t revision_ = 0;
  std::unordered_map<uint32_t, v1::Node> nodes_;
  std::vector<v1::Param> render_settings_;
  std::string undo_label_, redo_label_;
  std::string compile_error_;
};

// The node kinds of GetCatalogue, indexed.
class CatalogueIndex {
 public:
  void reset(const v1::Catalogue& catalogue);
  bool empty() const { return kinds_.empty(); }
  const v1::KindSpec* find(v1::NodeKind kind) const;
  const v1::Catalogue& catalogue() const { return catalogue_; }
  // True when a node of `kind` may hold children (operators, transforms, groups).
  bool can_have_children(v1::NodeKind kind) const;

 private:
  v1::Catalogue catalogue_;
  std::map<int, int> kinds_;  // kind number -> index in catalogue_.kinds
};

// Quaternion (x y z w, the proto's order) <-> Euler angles in degrees (XYZ), for the
// property editor; identity for a malformed value.
glm::vec3 quat_to_euler_degrees(const std::vector<float>& xyzw);
std::vector<float> euler_degrees_to_quat(glm::vec3 degrees);

// "Ball  T (0.00, 0.80, 0.00)  R (0.0, 0.0, 0.0)°": the node's name and the transform of its
// nearest rigid-transform ancestor (the status bar of §5.2, Fig. 5.2).
std::string describe_selection(const SceneMirror& scene, uint32_t id);

}  // namespace dfm::gui
