#include "scene/serialization.h"

#include "scene/image_asset.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <set>
#include <string_view>
#include <unordered_map>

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
    case ParamType::kVec3:
    case ParamType::kColor:
    case ParamType::kQuat: {
      json a = json::array();
      for (int c = 0; c < component_count(spec.type); ++c) a.push_back(readable(v[c]));
      return a;
    }
  }
  return json();  // not reached: every ParamType is a case above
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
    j["params"] = std::move(p);
  }
  if (!n.children.empty()) {
    json c = json::array();
    for (NodeId id : n.children) c.push_back(node_json(g, g.node(id)));
    j["children"] = std::move(c);  // moved: a copy would copy the whole subtree, level by level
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

// -- asset data: base64 (RFC 4648, standard alphabet, padded) of little-endian float32 --

constexpr char kBase64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::string encode_bytes(const uint8_t* bytes, size_t size) {
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (size_t i = 0; i < size; i += 3) {
    const size_t n = std::min<size_t>(3, size - i);
    const uint32_t v = uint32_t(bytes[i]) << 16 | uint32_t(n > 1 ? bytes[i + 1] : 0) << 8 | (n > 2 ? bytes[i + 2] : 0);
    out += kBase64[(v >> 18) & 63];
    out += kBase64[(v >> 12) & 63];
    out += n > 1 ? kBase64[(v >> 6) & 63] : '=';
    out += n > 2 ? kBase64[v & 63] : '=';
  }
  return out;
}

std::string encode_floats(const std::vector<float>& values) {
  std::vector<uint8_t> bytes(values.size() * 4);
  for (size_t i = 0; i < values.size(); ++i) {
    uint32_t u;
    std::memcpy(&u, &values[i], 4);
    for (int b = 0; b < 4; ++b) bytes[i * 4 + size_t(b)] = uint8_t(u >> (8 * b));  // little-endian on any host
  }
  return encode_bytes(bytes.data(), bytes.size());
}

// Strict: only the alphabet, padding only at the end, the unused bits of the last group
// zero (so every accepted text is the one encode_bytes writes), at most `max_bytes`.
Status decode_bytes(const std::string& text, size_t max_bytes, std::vector<uint8_t>* out) {
  if (text.size() % 4 != 0) return Status::invalid("data is not base64: its length is not a multiple of 4");
  int8_t value[256];
  std::memset(value, -1, sizeof value);
  for (int i = 0; i < 64; ++i) value[uint8_t(kBase64[i])] = int8_t(i);
  const size_t pad = text.size() >= 4 ? size_t(text[text.size() - 1] == '=') + size_t(text[text.size() - 2] == '=') : 0;
  const size_t bytes = text.size() / 4 * 3 - pad;
  if (bytes > max_bytes)
    return Status::invalid("data holds " + std::to_string(bytes) + " bytes; at most " + std::to_string(max_bytes) +
                           " are allowed");
  std::vector<uint8_t> raw(bytes + 2);
  for (size_t i = 0, o = 0; i < text.size(); i += 4, o += 3) {
    uint32_t v = 0;
    for (size_t k = 0; k < 4; ++k) {
      const char c = text[i + k];
      const bool padding = c == '=' && i + 4 == text.size() && k >= 4 - pad;
      if (!padding && value[uint8_t(c)] < 0)
        return Status::invalid("data is not base64: bad character at offset " + std::to_string(i + k));
      v = v << 6 | uint32_t(padding ? 0 : value[uint8_t(c)]);
    }
    if (i + 4 == text.size() && ((pad == 1 && (v & 0xff)) || (pad == 2 && (v & 0xffff))))
      return Status::invalid("data is not base64: non-zero bits after the last byte");
    raw[o] = uint8_t(v >> 16);
    raw[o + 1] = uint8_t(v >> 8);
    raw[o + 2] = uint8_t(v);
  }
  raw.resize(bytes);
  *out = std::move(raw);
  return {};
}

// Exactly `count` little-endian float32.
Status decode_floats(const std::string& text, size_t count, std::vector<float>* out) {
  std::vector<uint8_t> raw;
  if (Status s = decode_bytes(text, count * 4, &raw); !s.ok()) return s;
  if (raw.size() != count * 4)
    return Status::invalid("data holds " + std::to_string(raw.size()) + " bytes; the size needs " +
                           std::to_string(count * 4) + " (" + std::to_string(count) + " float32)");
  out->resize(count);
  for (size_t i = 0; i < count; ++i) {
    const uint32_t u = uint32_t(raw[i * 4]) | uint32_t(raw[i * 4 + 1]) << 8 | uint32_t(raw[i * 4 + 2]) << 16 |
                       uint32_t(raw[i * 4 + 3]) << 24;
    std::memcpy(&(*out)[i], &u, 4);
  }
  return {};
}

json asset_json(const Asset& a) {
  json j;
  j["id"] = a.id;
  j["name"] = a.name;
  j["kind"] = asset_kind_name(a.kind);
  if (a.kind == AssetKind::kImage) {  // the file as uploaded; decoded again on load
    j["format"] = a.format;
    j["data"] = encode_bytes(reinterpret_cast<const uint8_t*>(a.encoded->data()), a.encoded->size());
    return j;
  }
  const sdf::DistanceGrid& g = *a.grid;
  j["size"] = {g.size.x, g.size.y, g.size.z};
  j["origin"] = {readable(g.origin.x), readable(g.origin.y), readable(g.origin.z)};
  j["spacing"] = readable(g.spacing);
  j["data"] = encode_floats(g.values);
  return j;
}

// One entry of "assets"; validate_asset (through from_parts) checks the rest.
Status read_asset(const json& j, size_t index, Asset* out) {
  const std::string where = "asset " + std::to_string(index);
  if (!j.is_object()) return Status::invalid(where + ": an asset must be an object");
  for (const auto& [key, value] : j.items())
    if (key != "id" && key != "name" && key != "kind" && key != "size" && key != "origin" &&
        key != "spacing" && key != "data" && key != "format")
      return Status::invalid(where + ": unknown field '" + key + "'");
  if (!j.contains("id") || !j["id"].is_number_unsigned() || j["id"].get<uint64_t>() == 0 ||
      j["id"].get<uint64_t>() > kMaxAssetId)
    return Status::invalid(where + ": 'id' must be an integer in [1, " + std::to_string(kMaxAssetId) + "]");
  out->id = AssetId(j["id"].get<uint64_t>());
  const std::string here = "asset id " + std::to_string(out->id);
  if (!j.contains("name") || !j["name"].is_string()) return Status::invalid(here + ": 'name' must be a string");
  out->name = j["name"].get<std::string>();
  if (!j.contains("kind") || !j["kind"].is_string()) return Status::invalid(here + ": 'kind' must be a string");
  const std::optional<AssetKind> kind = parse_asset_kind(j["kind"].get<std::string>());
  if (!kind) return Status::invalid(here + ": unknown asset kind '" + j["kind"].get<std::string>() + "'");
  out->kind = *kind;
  if (*kind == AssetKind::kImage) {
    if (!j.contains("data") || !j["data"].is_string()) return Status::invalid(here + ": 'data' must be a string");
    std::vector<uint8_t> bytes;
    Status s = decode_bytes(j["data"].get_ref<const std::string&>(), kMaxImageFileBytes, &bytes);
    if (!s.ok()) return Status::invalid(here + ": " + s.message());
    Result<Asset> image = decode_image_asset(
        std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), out->name);
    if (!image.ok()) return Status::invalid(here + ": " + image.status().message());
    if (j.contains("format") && (!j["format"].is_string() || j["format"].get<std::string>() != image.value().format))
      return Status::invalid(here + ": 'format' does not match the data");
    const AssetId id = out->id;
    *out = image.value();
    out->id = id;
    return {};
  }
  auto grid = std::make_shared<sdf::DistanceGrid>();
  const json* size = j.contains("size") ? &j["size"] : nullptr;
  if (!size || !size->is_array() || size->size() != 3)
    return Status::invalid(here + ": 'size' must be an array of 3 integers");
  size_t samples = 1;
  for (int c = 0; c < 3; ++c) {
    const json& e = (*size)[size_t(c)];
    // Checked before the data is decoded, so a huge size cannot make the reader allocate.
    if (!e.is_number_unsigned() || e.get<uint64_t>() < 2 || e.get<uint64_t>() > uint64_t(kMaxGridSide))
      return Status::invalid(here + ": 'size' must hold integers in [2, " + std::to_string(kMaxGridSide) + "]");
    grid->size[c] = int(e.get<uint64_t>());
    samples *= size_t(grid->size[c]);
  }
  if (samples > kMaxGridSamples)
    return Status::invalid(here + ": a grid holds at most " + std::to_string(kMaxGridSamples) + " samples");
  const json* origin = j.contains("origin") ? &j["origin"] : nullptr;
  if (!origin || !origin->is_array() || origin->size() != 3)
    return Status::invalid(here + ": 'origin' must be an array of 3 numbers");
  for (int c = 0; c < 3; ++c) {
    if (!(*origin)[size_t(c)].is_number()) return Status::invalid(here + ": 'origin' must hold numbers");
    grid->origin[c] = to_float((*origin)[size_t(c)]);
  }
  if (!j.contains("spacing") || !j["spacing"].is_number()) return Status::invalid(here + ": 'spacing' must be a number");
  grid->spacing = to_float(j["spacing"]);
  if (!j.contains("data") || !j["data"].is_string()) return Status::invalid(here + ": 'data' must be a string");
  Status s = decode_floats(j["data"].get_ref<const std::string&>(), samples, &grid->values);
  if (!s.ok()) return Status::invalid(here + ": " + s.message());
  out->grid = std::move(grid);
  s = validate_asset(*out);
  if (!s.ok()) return Status::invalid(s.message());
  return {};
}

// A node of the file as read, before its place in the tree is known: what the reader
// needs to check it in tree order and then to store it. Its own fields are checked when
// its object ends; the first problem is kept, to be reported if the tree walk reaches it.
struct RawNode {
  Node node;                      // id, kind, name, values; parent and children come later
  NodeId id = kNoNode;
  std::vector<int32_t> children;  // indices of raw nodes; -1: an entry that is no object
  // Problems found before the id is known, reported with the node's place ("child 3 of
  // sphere (id 7)"), which only the tree walk knows; `late` is a whole message.
  enum class Early : uint8_t { kNone, kUnknownField, kBadId, kIdRange } early = Early::kNone;
  std::string unknown_key;
  std::string late;
};

// nlohmann's SAX interface, building the file's JSON as its DOM parser would, except that
// every node object (the value of "root", and each object in a node's "children") is
// turned into a RawNode the moment it ends and leaves behind a placeholder (a binary
// value, which JSON text cannot hold, whose subtype is the raw node's index). So the file
// is never held as one DOM of 100,000 objects: each node's few JSON values are freed as
// soon as they are read, which on a big file is most of the time the DOM costs.
class SceneSax : public nlohmann::json_sax<json> {
 public:
  json root;
  std::vector<RawNode> raw;
  bool too_many = false;

  bool null() override { return value(json(nullptr)); }
  bool boolean(bool v) override { return value(json(v)); }
  bool number_integer(number_integer_t v) override { return value(json(v)); }
  bool number_unsigned(number_unsigned_t v) override { return value(json(v)); }
  bool number_float(number_float_t v, const string_t&) override { return value(json(v)); }
  bool string(string_t& v) override { return value(json(std::move(v))); }
  bool binary(binary_t&) override { return false; }  // JSON text holds none
  bool start_object(std::size_t) override {
    const bool node = !stack_.empty() && (stack_.back().root_key || stack_.back().children);
    stack_.push_back({place(json(json::value_t::object)), node, false, false, stack_.empty(), false});
    return true;
  }
  bool key(string_t& k) override {
    Frame& f = stack_.back();
    f.root_key = f.top && k == "root";
    f.children_key = f.node && k == "children";
    element_ = &(*f.value)[k];
    return true;
  }
  bool end_object() override {
    const Frame f = stack_.back();
    stack_.pop_back();
    if (!f.node) return true;
    if (raw.size() >= kMaxNodes) {
      too_many = true;
      return false;  // stops the parse
    }
    raw.push_back(convert(*f.value));
    *f.value = json::binary({}, raw.size() - 1);
    return true;
  }
  bool start_array(std::size_t) override {
    const bool children = !stack_.empty() && stack_.back().children_key;
    stack_.push_back({place(json(json::value_t::array)), false, children, false, false, false});
    return true;
  }
  bool end_array() override {
    stack_.pop_back();
    return true;
  }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override { return false; }

  // The raw node a JSON value stands for, or -1 when it is not a node object.
  static int32_t raw_index(const json& j) {
    return j.is_binary() && j.get_binary().has_subtype() ? int32_t(j.get_binary().subtype()) : -1;
  }

 private:
  struct Frame {
    json* value;
    bool node;          // a node object
    bool children;      // a node's "children" array: its objects are nodes
    bool children_key;  // a node object whose current key is "children"
    bool top;           // the file's top-level object
    bool root_key;      // the top-level object, at its key "root"
  };

  json* place(json v) {
    if (stack_.empty()) {
      root = std::move(v);
      return &root;
    }
    Frame& f = stack_.back();
    if (f.value->is_array()) {
      f.value->get_ref<json::array_t&>().push_back(std::move(v));
      return &f.value->get_ref<json::array_t&>().back();
    }
    *element_ = std::move(v);
    return element_;
  }
  bool value(json v) {
    place(std::move(v));
    return true;
  }

  RawNode convert(const json& j) {
    RawNode r;
    const json* id_json = nullptr;
    const json* kind_json = nullptr;
    const json* name_json = nullptr;
    const json* params = nullptr;
    const json* children = nullptr;
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& key = it.key();
      if (key == "id") id_json = &*it;
      else if (key == "kind") kind_json = &*it;
      else if (key == "name") name_json = &*it;
      else if (key == "params") params = &*it;
      else if (key == "children") children = &*it;
      else {
        r.early = RawNode::Early::kUnknownField;
        r.unknown_key = key;
        return r;
      }
    }
    if (!id_json || !id_json->is_number_unsigned()) {
      r.early = RawNode::Early::kBadId;
      return r;
    }
    const uint64_t id64 = id_json->get<uint64_t>();
    if (id64 == 0 || id64 >= UINT32_MAX) {
      r.early = RawNode::Early::kIdRange;
      return r;
    }
    r.id = NodeId(id64);
    // Messages name the node by id (and kind, once known), not by its whole path.
    auto here_id = [&] { return "node id " + std::to_string(r.id); };
    if (!kind_json || !kind_json->is_string()) {
      r.late = here_id() + ": 'kind' must be a string";
      return r;
    }
    const std::string& kind_name = kind_json->get_ref<const std::string&>();
    const auto kind = kinds_.find(kind_name);
    if (kind == kinds_.end()) {
      r.late = here_id() + ": unknown kind '" + kind_name + "'";
      return r;
    }
    const KindSpec* k = kind->second;
    auto here = [&] { return std::string(k->name) + " (id " + std::to_string(r.id) + ")"; };
    if (!name_json || !name_json->is_string()) {
      r.late = here() + ": 'name' must be a string";
      return r;
    }
    r.node.id = r.id;
    r.node.kind = k->kind;
    r.node.name = name_json->get<std::string>();
    r.node.values = default_values(*k);
    if (params) {
      if (!params->is_object()) {
        r.late = here() + ": 'params' must be an object";
        return r;
      }
      for (auto it = params->begin(); it != params->end(); ++it) {
        const int i = find_param(*k, it.key());
        if (i < 0) {
          r.late = here() + ": " + k->name + " has no parameter '" + it.key() + "'";
          return r;
        }
        Status s = read_param(k->params[size_t(i)], *it, values_);
        if (!s.ok()) {
          r.late = here() + ": " + s.message();
          return r;
        }
        std::copy(values_.begin(), values_.end(), r.node.values.begin() + long(value_offset(*k, i)));
      }
    }
    if (children) {
      if (!children->is_array()) {
        r.late = here() + ": 'children' must be an array";
        return r;
      }
      r.children.reserve(children->size());
      for (const json& c : *children) r.children.push_back(raw_index(c));
    }
    return r;
  }

  std::vector<Frame> stack_;
  json* element_ = nullptr;  // where the value after the current key goes
  std::unordered_map<std::string_view, const KindSpec*> kinds_ = [] {
    std::unordered_map<std::string_view, const KindSpec*> m;
    for (const KindSpec& k : catalogue()) m.emplace(k.name, &k);
    return m;
  }();
  std::vector<float> values_;
};

// Walks the tree from the root in file order, reporting the first problem it meets (a
// node's own, or its place: depth, count, duplicate id) and storing each node with its
// parent and children; the scene rules are from_parts'.
struct Reader {
  std::vector<RawNode>& raw;
  std::map<NodeId, Node> nodes;

  // `where` names the node for messages before its id is known: "root", or "child 3 of
  // sphere (id 7)" (built only when needed).
  Status read(int32_t index, NodeId parent, int depth, const std::function<std::string()>& where) {
    if (depth > kMaxDepth)
      return Status::invalid("the tree is nested more than " + std::to_string(kMaxDepth) + " levels deep");
    if (nodes.size() >= kMaxNodes) return Status::invalid("too many nodes");
    if (index < 0) return Status::invalid(where() + ": a node must be an object");
    RawNode& r = raw[size_t(index)];
    switch (r.early) {
      case RawNode::Early::kNone: break;
      case RawNode::Early::kUnknownField: return Status::invalid(where() + ": unknown field '" + r.unknown_key + "'");
      case RawNode::Early::kBadId: return Status::invalid(where() + ": 'id' must be a positive integer");
      case RawNode::Early::kIdRange: return Status::invalid(where() + ": id out of range");
    }
    const NodeId id = r.id;
    if (nodes.count(id)) return Status::invalid("node id " + std::to_string(id) + ": duplicate id");
    if (!r.late.empty()) return Status::invalid(r.late);
    r.node.parent = parent;
    const std::vector<int32_t> children = std::move(r.children);
    Node& stored = nodes.emplace(id, std::move(r.node)).first->second;
    std::vector<NodeId> ids;
    ids.reserve(children.size());
    for (size_t i = 0; i < children.size(); ++i) {
      const std::function<std::string()> child_where = [&] {
        return "child " + std::to_string(i) + " of " + kind_spec(stored.kind).name + " (id " +
               std::to_string(id) + ")";
      };
      Status s = read(children[i], id, depth + 1, child_where);
      if (!s.ok()) return s;
      ids.push_back(raw[size_t(children[i])].id);
    }
    stored.children = std::move(ids);  // `stored` stays valid: std::map never moves its nodes
    return {};
  }
};

// The asset a node names: a distance_grid's `grid` (its first value), a material's `image`.
AssetId asset_reference(const Node& n) {
  if (n.kind == NodeKind::kDistanceGrid && !n.values.empty()) return AssetId(n.values[0]);
  if (n.kind == NodeKind::kMaterial) {
    const KindSpec& k = kind_spec(n.kind);
    const int i = find_param(k, "image");
    if (i >= 0 && n.values.size() > value_offset(k, i)) return AssetId(n.values[value_offset(k, i)]);
  }
  return kNoAsset;
}

}  // namespace

std::string save_scene_json(const SceneGraph& scene) {
  json j;
  j["format"] = "dfm-scene";
  j["version"] = kSceneFormatVersion;
  j["next_id"] = scene.next_id();
  j["next_asset_id"] = scene.next_asset_id();
  j["name_counters"] = scene.name_counters();
  json r = json::object();
  const auto& specs = render_setting_specs();
  for (size_t i = 0; i < specs.size(); ++i)
    r[specs[i].name] = param_json(specs[i], &scene.render_values()[i]);
  j["render"] = r;
  json assets = json::array();
  if (!scene.assets().empty()) {
    std::set<AssetId> named;  // only these are written: a file keeps what its nodes use
    for (const auto& [nid, n] : scene.nodes()) named.insert(asset_reference(n));
    for (const auto& [id, a] : scene.assets())
      if (named.count(id)) assets.push_back(asset_json(a));
  }
  j["assets"] = assets;
  j["root"] = node_json(scene, scene.node(kRootId));
  return j.dump(2) + "\n";
}

Result<SceneGraph> parse_scene_json(std::string_view text) {
  SceneSax sax;
  const bool parsed = json::sax_parse(text.begin(), text.end(), &sax);
  if (sax.too_many) return Status::invalid("too many nodes");
  if (!parsed) return Status::invalid("not a scene file: the JSON is damaged or truncated");
  json& j = sax.root;
  if (!j.is_object() || !j.contains("format") || !j["format"].is_string() ||
      j["format"].get<std::string>() != "dfm-scene")
    return Status::invalid("not a scene file: 'format' must be \"dfm-scene\"");
  if (!j.contains("version") || !j["version"].is_number_integer())
    return Status::invalid("scene file has no integer 'version'");
  const int64_t version = j["version"].get<int64_t>();
  if (version < kOldestSceneFormatVersion || version > kSceneFormatVersion)
    return Status::invalid("unsupported scene file version " + std::to_string(version) +
                           " (this build reads versions " + std::to_string(kOldestSceneFormatVersion) +
                           " to " + std::to_string(kSceneFormatVersion) + ")");
  for (const auto& [key, value] : j.items()) {
    const bool v1 = key == "format" || key == "version" || key == "next_id" || key == "name_counters" ||
                    key == "render" || key == "root";
    const bool v2 = key == "next_asset_id" || key == "assets";  // version 2: assets
    if (!v1 && !(v2 && version >= 2)) return Status::invalid("scene file: unknown field '" + key + "'");
  }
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
  AssetId next_asset_id = 1;
  if (j.contains("next_asset_id")) {
    if (!j["next_asset_id"].is_number_unsigned() || j["next_asset_id"].get<uint64_t>() == 0 ||
        j["next_asset_id"].get<uint64_t>() > kMaxAssetId + 1)
      return Status::invalid("scene file: 'next_asset_id' must be an integer in [1, " +
                             std::to_string(kMaxAssetId + 1) + "]");
    next_asset_id = AssetId(j["next_asset_id"].get<uint64_t>());
  }
  std::map<AssetId, Asset> assets;
  if (j.contains("assets")) {
    if (!j["assets"].is_array()) return Status::invalid("'assets' must be an array");
    size_t index = 0;
    for (const json& a : j["assets"]) {
      Asset asset;
      Status s = read_asset(a, index++, &asset);
      if (!s.ok()) return s;
      const AssetId id = asset.id;
      if (!assets.emplace(id, std::move(asset)).second)
        return Status::invalid("asset id " + std::to_string(id) + ": duplicate id");
    }
  }
  if (!j.contains("root")) return Status::invalid("scene file has no 'root'");
  Reader reader{sax.raw, {}};
  Status s = reader.read(SceneSax::raw_index(j["root"]), kNoNode, 0, [] { return std::string("root"); });
  if (!s.ok()) return s;
  if (!assets.empty()) {
    // Assets no node names are dropped, as save_scene_json leaves them out (older files
    // may hold some): a loaded scene holds only what it uses.
    std::set<AssetId> named;
    for (const auto& [nid, n] : reader.nodes) named.insert(asset_reference(n));
    for (auto it = assets.begin(); it != assets.end();) it = named.count(it->first) ? std::next(it) : assets.erase(it);
  }
  Result<SceneGraph> g = SceneGraph::from_parts(std::move(reader.nodes), NodeId(j["next_id"].get<uint64_t>()),
                                                std::move(counters), std::move(render), std::move(assets),
                                                next_asset_id);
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
