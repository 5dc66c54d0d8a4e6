#include "rpc/journal.h"

#include <cinttypes>
#include <cstdio>

#include "rpc/scene_host.h"
#include "scene/image_asset.h"
#include "scene/serialization.h"

namespace dfm::rpc::journal {

using scene::Result;
using scene::Status;

// -- replay --

size_t replay(SceneHost& host, const std::vector<std::string>& records, const StateDir::Log& log) {
  size_t as_recorded = 0;
  const EditOrigin origin{};
  for (const std::string& body : records) {
    Reader r(body);
    Head h;
    if (!read_head(r, &h)) {
      log("state: a journal record has a bad head; skipped");
      continue;
    }
    Status st;
    uint64_t revision = 0;
    bool fields_ok = true;
    auto take = [&](auto result) {
      if (result.ok()) revision = host.revision();
      else st = result.status();
    };
    switch (h.op) {
      case Op::kAddNode: {
        scene::AddNodeRequest req;
        if (!(fields_ok = r.add_request(&req))) break;
        take(host.add_node(req, origin));
        break;
      }
      case Op::kAddGrid:
      case Op::kAddImage: {
        scene::Asset asset;
        scene::AddNodeRequest req;
        if (!(fields_ok = r.asset(&asset) && r.add_request(&req))) break;
        take(h.op == Op::kAddGrid ? host.add_grid(std::move(asset), std::move(req), origin)
                                  : host.add_image(std::move(asset), std::move(req), origin));
        break;
      }
      case Op::kDelete: {
        uint32_t id = 0;
        uint8_t subtree = 0;
        if (!(fields_ok = r.u32(&id) && r.u8(&subtree))) break;
        take(host.delete_node(id, subtree != 0, origin));
        break;
      }
      case Op::kSetParams: {
        uint32_t id = 0;
        scene::ParamList params;
        if (!(fields_ok = r.u32(&id) && r.params(&params))) break;
        take(host.set_params(id, params, origin));
        break;
      }
      case Op::kRename: {
        uint32_t id = 0;
        std::string name;
        if (!(fields_ok = r.u32(&id) && r.bytes(&name))) break;
        take(host.rename(id, name, origin));
        break;
      }
      case Op::kMove: {
        uint32_t id = 0, parent = 0;
        int32_t index = 0;
        if (!(fields_ok = r.u32(&id) && r.u32(&parent) && r.i32(&index))) break;
        take(host.move_node(id, parent, index, origin));
        break;
      }
      case Op::kRenderSettings: {
        scene::ParamList params;
        if (!(fields_ok = r.params(&params))) break;
        take(host.set_render_settings(params, origin));
        break;
      }
      case Op::kUndo:
        take(host.undo(origin));
        break;
      case Op::kRedo:
        take(host.redo(origin));
        break;
      case Op::kBeginGroup: {
        std::string label;
        if (!(fields_ok = r.bytes(&label))) break;
        revision = host.begin_group(label, origin);
        break;
      }
      case Op::kEndGroup:
        revision = host.end_group(origin);
        break;
      case Op::kLoad: {
        std::string content;
        if (!(fields_ok = r.bytes(&content))) break;
        take(host.load(content, origin));
        break;
      }
      case Op::kState: {
        std::string content;
        uint64_t topology = 0;
        if (!(fields_ok = r.bytes(&content) && r.u64(&topology))) break;
        st = host.restore_state(content, h.revision, topology);
        if (st.ok()) revision = host.revision();
        break;
      }
    }
    const std::string what = "state: journal record " + std::to_string(h.sequence) + " (" + op_name(h.op) + ")";
    if (!fields_ok || !r.done()) {
      log(what + " does not decode; skipped");
    } else if (!st.ok()) {
      log(what + " did not replay: " + st.message());
    } else if (revision != h.revision) {
      log(what + " replayed to revision " + std::to_string(revision) + ", recorded " +
          std::to_string(h.revision));
    } else {
      ++as_recorded;
    }
  }
  return as_recorded;
}

}  // namespace dfm::rpc::journal
