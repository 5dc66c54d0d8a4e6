#include "scene_mirror.h"

#include <cmath>
#include <cstdio>

namespace dfm::gui {

bool SceneMirror::apply(const v1::SceneEvent& event) {
  using E = v1::SceneEvent;
  switch (event.kind()) {
    case E::SNAPSHOT:
    case E::SCENE_REPLACED:
      replace(event.scene());
      compile_error_.clear();
      break;
    case E::COMPILE_FAILED:
      compile_error_ = event.message();
      return true;  // the scene itself is as it was; the revision is the failed one's
    default:
      if (!has_snapshot_) return false;
      switch (event.kind()) {
        case E::NODE_ADDED:
        case E::PARAMS_CHANGED:
        case E::NODE_RENAMED:
        case E::NODE_MOVED:
          for (const v1::Node& n : event.nodes()) upsert(n);
          break;
        case E::NODE_DELETED:
          for (uint32_t id : event.removed_ids()) remove(id);
          for (const v1::Node& n : event.nodes()) upsert(n);
          break;
        case E::RENDER_SETTINGS_CHANGED:
          render_settings_.assign(event.scene().render_settings().begin(),
                                  event.scene().render_settings().end());
          break;
        default: break;
      }
      if (event.kind() == E::NODE_ADDED || event.kind() == E::NODE_DELETED ||
          event.kind() == E::NODE_MOVED)
        compile_error_.clear();
      // Incremental events do not carry the undo labels; the one just made is the label.
      if (!event.label().empty()) {
        undo_label_ = event.label();
        redo_label_.clear();
      }
  }
  if (event.revision() > revision_) revision_ = event.revision();
  return true;
}

void SceneMirror::clear() {
  has_snapshot_ = false;
  revision_ = 0;
  nodes_.clear();
  render_settings_.clear();
  undo_label_.clear();
  redo_label_.clear();
  compile_error_.clear();
}

void SceneMirror::replace(const v1::Scene& scene) {
  nodes_.clear();
  for (const v1::Node& n : scene.nodes()) nodes_[n.id()] = n;
  render_settings_.assign(scene.render_settings().begin(), scene.render_settings().end());
  undo_label_ = scene.undo_label();
  redo_label_ = scene.redo_label();
  revision_ = scene.revision();
  has_snapshot_ = true;
}

void SceneMirror::upsert(const v1::Node& node) { nodes_[node.id()] = node; }

void SceneMirror::remove(uint32_t id) { nodes_.erase(id); }

const v1::Node* SceneMirror::find(uint32_t id) const {
  const auto it = nodes_.find(id);
  return it == nodes_.end() ? nullptr : &it->second;
}

bool SceneMirror::is_ancestor_or_self(uint32_t ancestor, uint32_t id) const {
  // Bounded walk: a corrupt mirror (a cycle) must not hang the UI.
  for (size_t guard = 0; id != 0 && guard <= nodes_.size(); ++guard) {
    if (id == ancestor) return true;
    const v1::Node* n = find(id);
    if (!n) return false;
    id = n->parent();
  }
  return false;
}

const v1::Param* SceneMirror::param(uint32_t id, const std::string& name) const {
  const v1::Node* n = find(id);
  if (!n) return nullptr;
  for (const v1::Param& p : n->params())
    if (p.name() == name) return &p;
  return nullptr;
}

void SceneMirror::set_param_local(uint32_t id, const std::string& name,
                                  const std::vector<float>& value) {
  const auto it = nodes_.find(id);
  if (it == nodes_.end()) return;
  for (v1::Param& p : *it->second.mutable_params()) {
    if (p.name() != name) continue;
    p.clear_value();
    for (float v : value) p.add_value(v);
  }
}

void CatalogueIndex::reset(const v1::Catalogue& catalogue) {
  catalogue_ = catalogue;
  kinds_.clear();
  for (int i = 0; i < catalogue_.kinds_size(); ++i) kinds_[int(catalogue_.kinds(i).kind())] = i;
}

const v1::KindSpec* CatalogueIndex::find(v1::NodeKind kind) const {
  const auto it = kinds_.find(int(kind));
  return it == kinds_.end() ? nullptr : &catalogue_.kinds(it->second);
}

bool CatalogueIndex::can_have_children(v1::NodeKind kind) const {
  const v1::KindSpec* k = find(kind);
  return k && k->max_children() != 0;
}

glm::vec3 quat_to_euler_degrees(const std::vector<float>& q) {
  if (q.size() != 4) return glm::vec3(0.0f);
  glm::quat g(q[3], q[0], q[1], q[2]);  // glm's constructor takes w first
  if (glm::dot(g, g) < 1e-12f) return glm::vec3(0.0f);
  glm::vec3 e = glm::degrees(glm::eulerAngles(glm::normalize(g)));
  for (int i = 0; i < 3; ++i)
    if (std::fabs(e[i]) < 5e-5f) e[i] = 0.0f;  // no "-0.0" in the panel
  return e;
}

std::vector<float> euler_degrees_to_quat(glm::vec3 degrees) {
  const glm::quat g(glm::radians(degrees));
  return {g.x, g.y, g.z, g.w};
}

std::string describe_selection(const SceneMirror& scene, uint32_t id) {
  const v1::Node* node = scene.find(id);
  if (!node) return id ? "(unknown node " + std::to_string(id) + ")" : "nothing selected";
  std::string out = node->name();
  for (const v1::Node* n = node; n; n = scene.find(n->parent())) {
    if (n->kind() != v1::NODE_KIND_RIGID_TRANSFORM) continue;
    const v1::Param* t = scene.param(n->id(), "translation");
    const v1::Param* r = scene.param(n->id(), "rotation");
    char buf[160];
    if (t && t->value_size() == 3) {
      std::snprintf(buf, sizeof buf, "  T (%.3f, %.3f, %.3f)", double(t->value(0)),
                    double(t->value(1)), double(t->value(2)));
      out += buf;
    }
    if (r && r->value_size() == 4) {
      const glm::vec3 e = quat_to_euler_degrees({r->value().begin(), r->value().end()});
      std::snprintf(buf, sizeof buf, "  R (%.1f, %.1f, %.1f) deg", double(e.x), double(e.y),
                    double(e.z));
      out += buf;
    }
    out += "  [" + n->name() + "]";
    break;
  }
  return out;
}

}  // namespace dfm::gui
