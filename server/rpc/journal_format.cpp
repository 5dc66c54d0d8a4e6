#include "rpc/journal.h"

#include <array>
#include <cstring>

#include "scene/image_asset.h"

namespace dfm::rpc::journal {

using scene::Result;
using scene::Status;

namespace {

const std::array<uint32_t, 256>& crc_table() {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  return table;
}

uint32_t load_u32(const char* p) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | uint8_t(p[i]);
  return v;
}

}  // namespace

uint32_t crc32(const void* data, size_t size, uint32_t crc) {
  const auto& t = crc_table();
  const auto* p = static_cast<const uint8_t*>(data);
  crc = ~crc;
  for (size_t i = 0; i < size; ++i) crc = t[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

const char* op_name(Op op) {
  switch (op) {
    case Op::kAddNode: return "add node";
    case Op::kAddGrid: return "add grid";
    case Op::kAddImage: return "add image";
    case Op::kDelete: return "delete";
    case Op::kSetParams: return "set params";
    case Op::kRename: return "rename";
    case Op::kMove: return "move";
    case Op::kRenderSettings: return "render settings";
    case Op::kUndo: return "undo";
    case Op::kRedo: return "redo";
    case Op::kBeginGroup: return "begin group";
    case Op::kEndGroup: return "end group";
    case Op::kLoad: return "load";
    case Op::kState: return "state";
  }
  return "?";
}

// -- Writer / Reader --

void Writer::u32(uint32_t v) {
  for (int i = 0; i < 4; ++i) out_.push_back(char((v >> (8 * i)) & 0xFF));
}
void Writer::u64(uint64_t v) {
  for (int i = 0; i < 8; ++i) out_.push_back(char((v >> (8 * i)) & 0xFF));
}
void Writer::f32(float v) {
  uint32_t bits;
  std::memcpy(&bits, &v, 4);
  u32(bits);
}
void Writer::bytes(std::string_view s) {
  u64(s.size());
  out_.append(s.data(), s.size());
}
void Writer::floats(const std::vector<float>& v) {
  u64(v.size());
  const size_t at = out_.size();
  out_.resize(at + v.size() * 4);
  // Little-endian hosts only (as the scene files' samples, serialization.h).
  if (!v.empty()) std::memcpy(&out_[at], v.data(), v.size() * 4);
}
void Writer::params(const scene::ParamList& p) {
  u32(uint32_t(p.size()));
  for (const scene::ParamValue& v : p) {
    bytes(v.name);
    floats(v.value);
  }
}
void Writer::add_request(const scene::AddNodeRequest& r) {
  u32(uint32_t(r.kind));
  u32(r.parent);
  i32(r.index);
  bytes(r.name);
  params(r.params);
  u32(uint32_t(r.adopt.size()));
  for (scene::NodeId id : r.adopt) u32(id);
}
void Writer::asset(const scene::Asset& a) {
  bytes(a.name);
  u32(uint32_t(a.kind));
  if (a.kind == scene::AssetKind::kGrid && a.grid) {
    u8(1);
    i32(a.grid->size.x);
    i32(a.grid->size.y);
    i32(a.grid->size.z);
    f32(a.grid->origin.x);
    f32(a.grid->origin.y);
    f32(a.grid->origin.z);
    f32(a.grid->spacing);
    floats(a.grid->values);
  } else if (a.kind == scene::AssetKind::kImage && a.encoded) {
    u8(2);
    bytes(*a.encoded);
  } else {
    u8(0);
  }
}

bool Reader::u8(uint8_t* v) {
  if (in_.size() - at_ < 1) return false;
  *v = uint8_t(in_[at_++]);
  return true;
}
bool Reader::u32(uint32_t* v) {
  if (in_.size() - at_ < 4) return false;
  *v = load_u32(in_.data() + at_);
  at_ += 4;
  return true;
}
bool Reader::u64(uint64_t* v) {
  uint32_t lo = 0, hi = 0;
  if (in_.size() - at_ < 8 || !u32(&lo) || !u32(&hi)) return false;
  *v = uint64_t(hi) << 32 | lo;
  return true;
}
bool Reader::i32(int32_t* v) {
  uint32_t u = 0;
  if (!u32(&u)) return false;
  *v = int32_t(u);
  return true;
}
bool Reader::f32(float* v) {
  uint32_t u = 0;
  if (!u32(&u)) return false;
  std::memcpy(v, &u, 4);
  return true;
}
bool Reader::bytes(std::string* s) {
  uint64_t n = 0;
  if (!u64(&n) || n > in_.size() - at_) return false;
  s->assign(in_.data() + at_, size_t(n));
  at_ += size_t(n);
  return true;
}
bool Reader::floats(std::vector<float>* v) {
  uint64_t n = 0;
  if (!u64(&n) || n > (in_.size() - at_) / 4) return false;
  v->resize(size_t(n));
  if (n) std::memcpy(v->data(), in_.data() + at_, size_t(n) * 4);
  at_ += size_t(n) * 4;
  return true;
}
bool Reader::params(scene::ParamList* p) {
  uint32_t n = 0;
  if (!u32(&n) || n > in_.size() - at_) return false;
  p->resize(n);
  for (scene::ParamValue& v : *p)
    if (!bytes(&v.name) || !floats(&v.value)) return false;
  return true;
}
bool Reader::add_request(scene::AddNodeRequest* r) {
  uint32_t kind = 0, n = 0;
  if (!u32(&kind) || !u32(&r->parent) || !i32(&r->index) || !bytes(&r->name) || !params(&r->params) ||
      !u32(&n) || n > (in_.size() - at_) / 4)
    return false;
  r->kind = scene::NodeKind(kind);
  r->adopt.resize(n);
  for (scene::NodeId& id : r->adopt)
    if (!u32(&id)) return false;
  return true;
}
bool Reader::asset(scene::Asset* a) {
  uint32_t kind = 0;
  uint8_t data = 0;
  if (!bytes(&a->name) || !u32(&kind) || !u8(&data)) return false;
  a->kind = scene::AssetKind(kind);
  if (data == 1) {
    auto grid = std::make_shared<sdf::DistanceGrid>();
    if (!i32(&grid->size.x) || !i32(&grid->size.y) || !i32(&grid->size.z) || !f32(&grid->origin.x) ||
        !f32(&grid->origin.y) || !f32(&grid->origin.z) || !f32(&grid->spacing) || !floats(&grid->values))
      return false;
    a->grid = std::move(grid);
  } else if (data == 2) {
    std::string encoded;
    if (!bytes(&encoded)) return false;
    Result<scene::Asset> decoded = scene::decode_image_asset(encoded, a->name);
    if (!decoded.ok()) return false;
    *a = std::move(decoded.value());
  }
  return true;
}

// -- frames --

std::string frame(std::string_view body) {
  Writer w;
  w.u32(kFrameMagic);
  w.u32(uint32_t(body.size()));
  w.u32(crc32(body.data(), body.size()));
  std::string out = w.take();
  out.append(body.data(), body.size());
  return out;
}

Scan scan(std::string_view text) {
  Scan out;
  size_t at = 0;
  while (at < text.size()) {
    const size_t left = text.size() - at;
    if (left < kFrameHeader) {
      out.damage = "a record header cut short (" + std::to_string(left) + " of " +
                   std::to_string(kFrameHeader) + " bytes)";
      break;
    }
    const char* p = text.data() + at;
    if (load_u32(p) != kFrameMagic) {
      out.damage = "no record marker";
      break;
    }
    const uint32_t length = load_u32(p + 4);
    if (length > kMaxRecordBody) {
      out.damage = "a record length of " + std::to_string(length) + " bytes";
      break;
    }
    if (length > left - kFrameHeader) {
      out.damage = "a record cut short (" + std::to_string(left - kFrameHeader) + " of " +
                   std::to_string(length) + " bytes)";
      break;
    }
    if (crc32(p + kFrameHeader, length) != load_u32(p + 8)) {
      out.damage = "a record whose checksum does not match";
      break;
    }
    out.bodies.push_back(text.substr(at + kFrameHeader, length));
    at += kFrameHeader + length;
    out.good_bytes = at;
  }
  return out;
}

bool read_head(Reader& r, Head* head) {
  uint8_t op = 0;
  if (!r.u64(&head->sequence) || !r.u8(&op) || !r.u64(&head->revision)) return false;
  if (op < uint8_t(Op::kAddNode) || op > uint8_t(Op::kState)) return false;
  head->op = Op(op);
  return true;
}

// -- StateDir --

}  // namespace dfm::rpc::journal
