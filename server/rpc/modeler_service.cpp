// ModelerService: construction, the token check, the catalogue and server information.
// The other handlers live in modeler_service_*.cpp (see modeler_service.h).
#include "rpc/modeler_service.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <utility>
#include <vector>

#ifndef DFM_VERSION
#define DFM_VERSION "0.0.0"
#endif

namespace dfm::rpc {

namespace {

// The token the call sent, or nullptr when it sent none.
const grpc::string_ref* sent_token(const grpc::CallbackServerContext* ctx) {
  const auto& md = ctx->client_metadata();
  auto it = md.find(kTokenMetadataKey);
  return it == md.end() ? nullptr : &it->second;
}

}  // namespace

bool TokenCheck::admits(const grpc::CallbackServerContext* ctx) const {
  if (token_.empty()) return true;
  const grpc::string_ref* sent = sent_token(ctx);
  if (!sent) return false;
  const std::string given(sent->data(), sent->size());
  // Constant-time comparison: the token's prefix must not leak through timing.
  if (given.size() != token_.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < given.size(); ++i) diff |= uint8_t(given[i]) ^ uint8_t(token_[i]);
  return diff == 0;
}

grpc::Status TokenCheck::refusal(const grpc::CallbackServerContext* ctx) const {
  // Two messages, so that a user can tell "I forgot the token" from "my token is stale";
  // neither says anything about the right token.
  if (!sent_token(ctx)) {
    return {grpc::StatusCode::UNAUTHENTICATED,
            "this server requires a token and the call sent none: send it as call metadata "
            "'dfm-token' (dfm.connect(address, token=...), dfm-gui --token or $DFM_TOKEN)"};
  }
  return {grpc::StatusCode::UNAUTHENTICATED,
          "the token sent as call metadata 'dfm-token' is not this server's token (see the "
          "server's --token-file or $DFM_TOKEN)"};
}

ModelerService::ModelerService(SceneHost& host, ViewerRegistry& viewers, RenderEngine& engine,
                               std::string token)
    : host_(host), viewers_(viewers), engine_(engine), auth_(std::move(token)) {
  limit_protobuf_logs();  // before any request can make protobuf log
}

ModelerService::~ModelerService() { compute_.shutdown(); }

void ModelerService::note_origin(const EditOrigin& origin) {
  if (origin.interactive && origin.viewer) viewers_.mark_interacting(origin.viewer);
}

namespace {

struct ProcessMemory {
  uint64_t rss_bytes = 0;       // 0: unknown
  uint64_t peak_rss_bytes = 0;
};

// The server process's resident set now (/proc/self/statm, in pages) and its peak
// (getrusage, KiB on Linux). Linux only, like the rest of the daemon; 0 where unreadable.
ProcessMemory process_memory() {
  ProcessMemory m;
  if (std::FILE* f = std::fopen("/proc/self/statm", "r")) {
    unsigned long long size_pages = 0, resident_pages = 0;
    if (std::fscanf(f, "%llu %llu", &size_pages, &resident_pages) == 2) {
      const long page = sysconf(_SC_PAGESIZE);
      m.rss_bytes = resident_pages * uint64_t(page > 0 ? page : 4096);
    }
    std::fclose(f);
  }
  rusage usage{};
  if (getrusage(RUSAGE_SELF, &usage) == 0) m.peak_rss_bytes = uint64_t(usage.ru_maxrss) * 1024u;
  // The kernel updates its high-water mark lazily: it can lag the resident set just read.
  m.peak_rss_bytes = std::max(m.peak_rss_bytes, m.rss_bytes);
  return m;
}

template <typename T>
uint64_t vector_bytes(const std::vector<T>& v) {
  return uint64_t(v.capacity()) * sizeof(T);
}

// What the flattened scene holds in server memory, besides the grids and images it shares
// with the scene's assets (counted in asset_bytes).
uint64_t flat_scene_bytes(const scene::FlatScene& flat) {
  const sdf::Program& p = flat.program;
  return vector_bytes(p.code) + vector_bytes(p.params) + vector_bytes(p.leaf_pick_ids) +
         vector_bytes(p.object_code) + vector_bytes(p.objects) + vector_bytes(p.object_bounds) +
         vector_bytes(p.unbounded_objects) + vector_bytes(p.bvh) + vector_bytes(p.bvh_objects) +
         vector_bytes(flat.leaves) + vector_bytes(flat.lights) + vector_bytes(flat.materials) +
         vector_bytes(flat.slots) + vector_bytes(flat.blends);
}

}  // namespace

ModelerService::Unary* ModelerService::GetCatalogue(Ctx* ctx, const v1::GetCatalogueRequest*,
                                                    v1::Catalogue* out) {
  return unary(auth_, ctx, [&] {
    catalogue_to_proto(out);
    return grpc::Status::OK;
  });
}

ModelerService::Unary* ModelerService::GetServerInfo(Ctx* ctx, const v1::GetServerInfoRequest*,
                                                     v1::ServerInfo* out) {
  return unary(auth_, ctx, [&] {
    const EngineStats s = engine_.stats();
    out->set_version(DFM_VERSION);
    out->set_gl_renderer(s.gl_renderer);
    out->set_backend(s.backend);
    out->set_software(s.software);
    out->set_viewer_count(uint32_t(viewers_.viewer_count()));
    out->set_frame_stream_count(uint32_t(viewers_.stream_count()));
    out->set_scene_subscriber_count(uint32_t(scene_subscribers_.load()));
    out->set_program_generation(s.program_generation);
    out->set_scene_revision(host_.revision());
    out->set_frames_rendered(s.frames_rendered);
    out->set_last_compile_error(s.last_compile_error);
    out->set_last_compile_ms(s.last_compile_ms);
    out->set_grid_gpu_bytes(s.grid_gpu_bytes);
    const std::shared_ptr<const scene::SceneGraph> scene = host_.snapshot();
    out->set_asset_bytes(scene->asset_bytes());
    out->set_grid_count(uint32_t(scene->assets().size() - scene->image_count()));
    out->set_image_gpu_bytes(s.image_gpu_bytes);
    out->set_image_count(uint32_t(scene->image_count()));
    const ProcessMemory mem = process_memory();
    out->set_process_rss_bytes(mem.rss_bytes);
    out->set_process_peak_rss_bytes(mem.peak_rss_bytes);
    // The flattened scene of the current revision: the one the renderer and distance
    // queries use, flattened once per revision and shared, so asking for it costs nothing
    // more than the next frame would. Node count and slots come from the same revision.
    const FlatSnapshot flat = host_.flat_snapshot();
    out->set_node_count(uint32_t(flat.scene->nodes().size()));
    out->set_max_nodes(uint32_t(host_.limits().max_nodes));
    out->set_param_slots(uint32_t(flat.flat->program.params.size()));
    out->set_max_param_slots(host_.limits().max_param_slots);
    out->set_program_bytes(flat_scene_bytes(*flat.flat));
    out->set_history_bytes(host_.history_bytes());
    out->set_event_log_bytes(host_.event_log_bytes());
    const UploadStore::Stats uploads = mesh_jobs_.uploads().stats();
    out->set_upload_count(uint32_t(uploads.count));
    out->set_upload_bytes(uploads.bytes);
    out->set_scene_file_streams(uint32_t(file_streams_.load()));
    out->set_scene_file_stream_bytes(file_stream_bytes_.load());
    out->set_still_tiles_rendered(s.still_tiles_rendered);
    out->set_stills_completed(s.stills_completed);
    out->set_stills_cancelled(s.stills_cancelled);
    out->set_stills_refused(s.stills_refused);
    out->set_stills_in_flight(s.stills_in_flight);
    out->set_evaluation(s.evaluation == codegen::SceneEvaluation::kTemplates ? "templates" : "straight-line");
    out->set_programs_prepared(s.programs_prepared);
    out->set_preparing(s.preparing);
    out->set_still_step_budget(engine_.options().still_step_budget);
    return grpc::Status::OK;
  });
}

}  // namespace dfm::rpc
