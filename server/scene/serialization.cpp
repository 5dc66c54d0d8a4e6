#include "scene/serialization.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

namespace dfm::scene {
namespace {

using nlohmann::json;

// Deeper files are refused, not recursed into; above the graph's own limit, so every
// scene the edits can build loads again.
constexpr int kMaxDepth = int(kMaxTreeDepth) + 8;
constexpr size_t kMaxNodes = 1000000;

// The double whose shortest decimal form is the float's shortest round-trip form, so
// files read "0.1" rather than "0.10000000149011612" and still load bit for bit.
double readable(float f) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, f);
  double d = 0;
  std::from_chars(buf, r.ptr, d);
  return d;
}

json param_json(const ParamSpec& spec, const float* v) {
  switch (spec.type) {
    case ParamType::kFloat: return readable(v[0]);
    case ParamType::kInt: return int(v[0]);
    case ParamType::kBool: return v[0] != 0.0f;
    default: {
      json a = json::array();
      for (int c = 0; c < component_count(spec.type); ++c) a.push_back(readable(v[c]));
      return a;
    }
  }
}

json node_json(const SceneGraph& g, const Node& n) {
  json j;
  j["id"] = n.id;
  j["kind"] = kind_spec(n.kind).name;
  j["name"] = n.name;
  const KindSpec& k = kind_spec(n.kind);
  if (!k.params.empty()) {
    json p = json::object();
    for (size_t i = 0; i < k.params.size(); ++i)
      p[k.params[i].name] = param_json(k.params[i], n.values.data() + value_offset(k, int(i)));
    j["params"] = p;
  }
  if (!n.children.empty()) {
    json c = json::array();
    for (NodeId id : n.children) c.push_back(node_json(g, g.node(id)));
    j["children"] = c;
  }
  return j;
}

// A JSON number as a float. Doubles beyond the float range become infinities, which
// validate_param rejects; a plain cast of them would be undefined behaviour.
float to_float(const json& j) {
  const double d = j.get<double>();
  if (std::isfinite(d) && std::fabs(d) > double(std::numeric_limits<float>::max()))
    return d > 0 ? std::numeric_limits<float>::infinity() : -std::numeric_limits<float>::infinity();
  return float(d);
}

// Reads one parameter's JSON value into components; errors name the parameter.
Status read_param(const ParamSpec& spec, const json& j, std::vector<float>& out) {
  out.clear();
  const int n = component_count(spec.type);
  if (n == 1) {
    if (spec.type == ParamType::kBool && j.is_boolean()) {
      out.push_back(j.get<bool>() ? 1.0f : 0.0f);
    } else if (j.is_number()) {
      out.push_back(to_float(j));
    } else {
      return Status::invalid(std::string(spec.name) + " must be of type " + param_type_name(spec.type));
    }
  } else {
    if (!j.is_array() || int(j.size()) != n)
      return Status::invalid(std::string(spec.name) + " must be an array of " + std::to_string(n) +
                             " numbers");
    for (const json& e : j) {
      if (!e.is_number()) return Status::invalid(std::string(spec.name) + " must hold numbers");
      out.push_back(to_float(e));
    }
  }
  return validate_param(spec, out);
}

struct Reader {
  std::map<NodeId, Node> nodes;

  Status read(const json& j, NodeId parent, int depth, const std::string& where) {
    if (depth > kMaxDepth)
      return Status::invalid("the tree is nested more than " + std::to_string(kMaxDepth) + " levels deep");
    if (nodes.size() >= kMaxNodes) return Status::invalid("too many nodes");
    if (!j.is_object()) return Status::invalid(where + ": a node must be an object");
    for (const auto& [key, value] : j.items())
      if (key != "id" && key != "kind" && key != "name" && key != "params" && key != "children")
        return Status::invalid(where + ": unknown field '" + key + "'");
    if (!j.contains("id") || !j["id"].is_number_unsigned())
      return Status::invalid(where + ": 'id' must be a positive integer");
    const uint64_t id64 = j["id"].get<uint64_t>();
    if (id64 == 0 || id64 >= UINT32_MAX) return Status::invalid(where + ": id out of range");
    const NodeId id = NodeId(id64);
    // Messages name the node by id (and kind, once known), not by its whole path.
    std::string here = "node id " + std::to_string(id);
    if (nodes.count(id)) return Status::invalid(here + ": duplicate id");
    if (!j.contains("kind") || !j["kind"].is_string())
      return Status::invalid(here + ": 'kind' must be a string");
    const KindSpec* k = find_kind(j["kind"].get<std::string>());
    if (!k) return Status::invalid(here + ": unknown kind '" + j["kind"].get<std::string>() + "'");
    here = std::string(k->name) + " (id " + std::to_string(id) + ")";
    if (!j.contains("name") || !j["name"].is_string())
      return Status::invalid(here + ": 'name' must be a string");
    Node n;
    n.id = id;
    n.kind = k->kind;
    n.name = j["name"].get<std::string>();
    n.parent = parent;
    n.values = default_values(*k);
    if (j.contains("params")) {
      const json& p = j["params"];
      if (!p.is_object()) return Status::invalid(here + ": 'params' must be an object");
      for (const auto& [key, value] : p.items()) {
        const int i = find_param(*k, key);
        if (i < 0) return Status::invalid(here + ": " + k->name + " has no parameter '" + key + "'");
        std::vector<float> v;
        Status s = read_param(k->params[size_t(i)], value, v);
        if (!s.ok()) return Status::invalid(here + ": " + s.message());
        std::copy(v.begin(), v.end(), n.values.begin() + long(value_offset(*k, i)));
      }
    }
    nodes[id] = n;
    if (j.contains("children")) {
      const json& c = j["children"];
      if (!c.is_array()) return Status::invalid(here + ": 'children' must be an array");
      int index = 0;
      for (const json& child : c) {
        Status s = read(child, id, depth + 1, "child " + std::to_string(index++) + " of " + here);
        if (!s.ok()) return s;
        nodes[id].children.push_back(NodeId(child["id"].get<uint64_t>()));
      }
    }
    return {};
  }
};

}  // namespace

std::string save_scene_json(const SceneGraph& scene) {
  json j;
  j["format"] = "dfm-scene";
  j["version"] = kSceneFormatVersion;
  j["next_id"] = scene.next_id();
  j["name_counters"] = scene.name_counters();
  json r = json::object();
  const auto& specs = render_setting_specs();
  for (size_t i = 0; i < specs.size(); ++i)
    r[specs[i].name] = param_json(specs[i], &scene.render_values()[i]);
  j["render"] = r;
  j["root"] = node_json(scene, scene.node(kRootId));
  return j.dump(2) + "\n";
}

Result<SceneGraph> parse_scene_json(std::string_view text) {
  json j = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return Status::invalid("not a scene file: the JSON is damaged or truncated");
  if (!j.is_object() || !j.contains("format") || !j["format"].is_string() ||
      j["format"].get<std::string>() != "dfm-scene")
    return Status::invalid("not a scene file: 'format' must be \"dfm-scene\"");
  for (const auto& [key, value] : j.items())
    if (key != "format" && key != "version" && key != "next_id" && key != "name_counters" &&
        key != "render" && key != "root")
      return Status::invalid("scene file: unknown field '" + key + "'");
  if (!j.contains("version") || !j["version"].is_number_integer())
    return Status::invalid("scene file has no integer 'version'");
  const int version = j["version"].get<int>();
  if (version != kSceneFormatVersion)
    return Status::invalid("unsupported scene file version " + std::to_string(version) +
                           " (this build reads version " + std::to_string(kSceneFormatVersion) + ")");
  if (!j.contains("next_id") || !j["next_id"].is_number_unsigned() ||
      j["next_id"].get<uint64_t>() >= UINT32_MAX)
    return Status::invalid("scene file: 'next_id' must be a positive 32-bit integer");
  std::map<std::string, uint32_t> counters;
  if (j.contains("name_counters")) {
    if (!j["name_counters"].is_object()) return Status::invalid("'name_counters' must be an object");
    for (const auto& [key, value] : j["name_counters"].items()) {
      if (!find_kind(key)) return Status::invalid("name_counters: unknown kind '" + key + "'");
      if (!value.is_number_unsigned() || value.get<uint64_t>() >= UINT32_MAX)
        return Status::invalid("name_counters: '" + key + "' must be a non-negative integer");
      counters[key] = value.get<uint32_t>();
    }
  }
  const auto& specs = render_setting_specs();
  std::vector<float> render;
  for (const ParamSpec& s : specs) render.push_back(s.value[0]);
  if (j.contains("render")) {
    if (!j["render"].is_object()) return Status::invalid("'render' must be an object");
    for (const auto& [key, value] : j["render"].items()) {
      auto it = std::find_if(specs.begin(), specs.end(), [&](const ParamSpec& s) { return key == s.name; });
      if (it == specs.end()) return Status::invalid("render: unknown setting '" + key + "'");
      std::vector<float> v;
      Status s = read_param(*it, value, v);
      if (!s.ok()) return Status::invalid("render: " + s.message());
      render[size_t(it - specs.begin())] = v[0];
    }
  }
  if (!j.contains("root")) return Status::invalid("scene file has no 'root'");
  Reader reader;
  Status s = reader.read(j["root"], kNoNode, 0, "root");
  if (!s.ok()) return s;
  Result<SceneGraph> g = SceneGraph::from_parts(std::move(reader.nodes), NodeId(j["next_id"].get<uint64_t>()),
                                                std::move(counters), std::move(render));
  // Whatever rule the file breaks, for the caller it is a damaged file: invalid input.
  if (!g.ok()) return Status::invalid("invalid scene: " + g.status().message());
  return g;
}

Status load_scene_json(std::string_view text, SceneGraph* scene) {
  Result<SceneGraph> g = parse_scene_json(text);
  if (!g.ok()) return g.status();
  scene->replace_with(std::move(g.value()));
  return {};
}

}  // namespace dfm::scene
