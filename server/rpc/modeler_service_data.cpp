// ModelerService, data in and out: distance queries and slices (on the compute thread),
// images, uploads and mesh jobs (modeler_service.h).
#include <algorithm>
#include <memory>
#include <utility>
#include <vector>

#include "render/image_io.h"
#include "rpc/modeler_service.h"
#include "scene/distance_slice.h"
#include "scene/image_asset.h"
#include "sdf/evaluator.h"

namespace dfm::rpc {

using scene::Result;
using scene::Status;

namespace {

// Who a call comes from, for per-client upload limits: the `dfm-client-id` metadata when
// the client sends one (the Python client does: one id per dfm.Client), else the peer
// address, which names one connection ("ipv4:127.0.0.1:53412").
std::string client_key(const grpc::CallbackServerContext* ctx) {
  const auto& md = ctx->client_metadata();
  const auto it = md.find("dfm-client-id");
  if (it != md.end() && !it->second.empty() && it->second.size() <= 128)
    return "id:" + std::string(it->second.data(), it->second.size());
  return "peer:" + ctx->peer();
}

}  // namespace

// Validation and the copy out of the request run on the gRPC thread, so a refused query
// answers at once and queues nothing; evaluation runs on the compute thread. The packed
// form computes node ids only when asked (they cost evaluator work and 4 bytes a point).
ModelerService::Unary* ModelerService::QueryDistance(Ctx* ctx, const v1::DistanceRequest* req,
                                                     v1::DistanceResponse* out) {
  return deferred(auth_, ctx, [&](const Reply& reply) -> Status {
    Result<std::vector<glm::vec3>> parsed = distance_points_from_proto(*req, kMaxDistancePoints);
    if (!parsed.ok()) return parsed.status();
    const bool packed = distance_reply_packed(*req);
    const bool want_ids = !packed || req->want_node_ids();
    auto points = std::make_shared<std::vector<glm::vec3>>(std::move(parsed.value()));
    FlatSnapshot snap = host_.flat_snapshot();
    compute_.post([reply, out, points, packed, want_ids, snap = std::move(snap)] {
      const size_t n = points->size();
      if (packed) {
        std::vector<float> d(n);
        std::vector<uint32_t> ids(want_ids ? n : 0);
        sdf::evaluate_distances(snap.flat->program, points->data(), n, d.data(),
                                want_ids ? ids.data() : nullptr);
        words_to_le_bytes(d.data(), n, out->mutable_distances_f32());
        if (want_ids) words_to_le_bytes(ids.data(), n, out->mutable_node_ids_u32());
      } else {
        out->mutable_distances()->Resize(int(n), 0.0f);
        out->mutable_node_ids()->Resize(int(n), 0u);
        sdf::evaluate_distances(snap.flat->program, points->data(), n,
                                out->mutable_distances()->mutable_data(),
                                out->mutable_node_ids()->mutable_data());
      }
      out->set_scene_revision(snap.revision);
      reply.finish(grpc::Status::OK);
    });
    return {};
  });
}

ModelerService::Unary* ModelerService::Slice(Ctx* ctx, const v1::SliceRequest* req,
                                             v1::SliceResponse* out) {
  return deferred(auth_, ctx, [&](const Reply& reply) -> Status {
    Result<scene::SliceSpec> parsed = slice_from_proto(*req, true);
    if (!parsed.ok()) return parsed.status();
    FlatSnapshot snap = host_.flat_snapshot();
    compute_.post([reply, out, spec = parsed.value(), snap = std::move(snap)] {
      const std::vector<glm::vec3> points = scene::slice_points(spec);
      std::vector<float> d(points.size());
      sdf::evaluate_distances(snap.flat->program, points.data(), points.size(), d.data(), nullptr);
      out->set_width(uint32_t(spec.width));
      out->set_height(uint32_t(spec.height));
      out->mutable_distances()->Add(d.begin(), d.end());
      if (spec.transfer != scene::SliceTransfer::kNone) {
        const std::vector<uint8_t> png = render::encode_png(
            render::Image{spec.width, spec.height, 3, scene::slice_image(spec, d)});
        out->set_png(png.data(), png.size());
      }
      out->set_scene_revision(snap.revision);
      reply.finish(grpc::Status::OK);
    });
    return {};
  });
}

// Decoding (at most 8 MiB of file) runs before the scene lock is taken; nothing is stored
// unless the file decodes and the edit is accepted.
ModelerService::Unary* ModelerService::AddImage(Ctx* ctx, const v1::AddImageRequest* req,
                                                v1::AddNodeResponse* out) {
  return unary(auth_, ctx, [&] {
    Result<scene::Asset> asset = scene::decode_image_asset(req->data(), req->name());
    if (!asset.ok()) return to_grpc(asset.status());
    scene::AddNodeRequest add;
    add.parent = req->parent();
    add.name = req->name();
    add.params = from_proto(req->params());
    const EditOrigin origin = from_proto(req->origin());
    return add_reply(host_.add_image(std::move(asset.value()), std::move(add), origin), origin,
                     out);
  });
}

ModelerService::Unary* ModelerService::GetImage(Ctx* ctx, const v1::GetImageRequest* req,
                                                v1::ImageData* out) {
  return unary(auth_, ctx, [&] {
    const std::shared_ptr<const scene::SceneGraph> scene = host_.snapshot();
    const scene::Asset* a = scene->find_asset(req->asset_id());
    if (!a || a->kind != scene::AssetKind::kImage) {
      return grpc::Status(grpc::StatusCode::NOT_FOUND,
                          "no image asset with id " + std::to_string(req->asset_id()));
    }
    render::Image image;
    int side = 0;
    image.pixels = scene::image_thumbnail(
        *a->image, int(std::min<uint32_t>(req->max_size(), 1u << 16)), &side);
    image.width = side;
    image.height = side;
    image.channels = 4;
    const std::vector<uint8_t> png = render::encode_png(image);
    out->set_width(uint32_t(side));
    out->set_height(uint32_t(side));
    out->set_png(png.data(), png.size());
    return grpc::Status::OK;
  });
}

ModelerService::Unary* ModelerService::BeginUpload(Ctx* ctx, const v1::BeginUploadRequest* req,
                                                   v1::BeginUploadResponse* out) {
  return unary(auth_, ctx, [&] {
    return reply(mesh_jobs_.uploads().begin(req->file_name(), req->total_bytes(), client_key(ctx)),
                 [out](const std::string& id) { out->set_upload_id(id); });
  });
}

ModelerService::Unary* ModelerService::UploadChunk(Ctx* ctx, const v1::UploadChunkRequest* req,
                                                   v1::UploadChunkResponse* out) {
  return unary(auth_, ctx, [&] {
    return reply(mesh_jobs_.uploads().append(req->upload_id(), req->offset(), req->data()),
                 [out](uint64_t received) { out->set_received(received); });
  });
}

grpc::ServerReadReactor<v1::UploadStreamRequest>* ModelerService::UploadStream(
    Ctx* ctx, v1::BeginUploadResponse* out) {
  return read_stream<v1::UploadStreamRequest>(
      auth_, ctx, [&] { return mesh_jobs_.upload_stream(out, client_key(ctx)); });
}

grpc::ServerWriteReactor<v1::JobUpdate>* ModelerService::ImportMesh(
    Ctx* ctx, const v1::ImportMeshRequest* req) {
  return stream<v1::JobUpdate>(auth_, ctx, [&] { return mesh_jobs_.import_mesh(*req); });
}

grpc::ServerWriteReactor<v1::JobUpdate>* ModelerService::ExportMesh(
    Ctx* ctx, const v1::ExportMeshRequest* req) {
  return stream<v1::JobUpdate>(auth_, ctx, [&] { return mesh_jobs_.export_mesh(*req); });
}

}  // namespace dfm::rpc
