// ModelerService, work for the render thread: one-off renders, picking, manipulator drags
// and the shader panel (modeler_service.h). Requests are checked here, on the gRPC
// thread; the engine answers through a Reply from its own thread.
#include <algorithm>
#include <chrono>
#include <memory>
#include <utility>

#include "rpc/modeler_service.h"
#include "scene/demo_scene.h"

namespace dfm::rpc {

using scene::Result;
using scene::Status;

namespace {

// The camera of a one-off render or pick: the request's, or the demo camera.
template <typename Request>
Result<scene::Camera> request_camera(const Request& req) {
  if (!req.has_camera()) return scene::demo_camera();
  Result<NamedCamera> c = from_proto(req.camera());
  if (!c.ok()) return c.status();
  return c.value().camera;
}

void vec_to_proto(glm::vec3 v, v1::Vec3* o) {
  o->set_x(v.x);
  o->set_y(v.y);
  o->set_z(v.z);
}

void to_proto(const RenderEngine& engine, const RenderEngine::ShaderState& st,
              v1::ShaderInfo* out) {
  out->set_generated_source(st.generated_source);
  out->set_custom_source(st.custom_source);
  out->set_custom_active(st.custom_active);
  out->set_custom_allowed(engine.options().allow_custom_shaders);
  out->set_topology_revision(st.topology_revision);
  out->set_program_generation(st.program_generation);
  out->set_frame_budget_ms(engine.options().frame_budget_ms);
  out->set_loop_cap(codegen::kCustomLoopCap);
}

}  // namespace

ModelerService::Unary* ModelerService::RenderImage(Ctx* ctx, const v1::RenderImageRequest* req,
                                                   v1::Frame* out) {
  return deferred(auth_, ctx, [&](const Reply& reply) -> grpc::Status {
    if (Status st = check_image_size(req->width(), req->height(), "image"); !st.ok()) {
      return to_grpc(st);
    }
    Result<scene::Camera> camera = request_camera(*req);
    if (!camera.ok()) return to_grpc(camera.status());
    Result<Encoding> enc = encoding_from_proto(req->encoding());
    if (!enc.ok()) return to_grpc(enc.status());
    const int quality = req->jpeg_quality() == 0 ? 90 : req->jpeg_quality();
    if (quality < 1 || quality > 100) {
      return to_grpc(Status::invalid("jpeg_quality must be in [1, 100]"));
    }
    if (req->supersample() > 2) {
      return to_grpc(Status::invalid("supersample must be 0, 1 or 2, got " +
                                     std::to_string(req->supersample())));
    }
    const int supersample = req->supersample() == 2 ? 2 : 1;
    // What cannot finish is refused before any work (RenderEngine::still_cost).
    if (const std::string refusal =
            engine_.still_cost_refusal(int(req->width()), int(req->height()), supersample);
        !refusal.empty()) {
      return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED, refusal);
    }
    // Asked between tiles, only until the call finishes (the context lives until then).
    auto cancelled = [ctx] {
      return ctx->IsCancelled() || std::chrono::system_clock::now() > ctx->deadline();
    };
    engine_.render_image(camera.value(), int(req->width()), int(req->height()), enc.value(),
                         quality, supersample, [reply, out](Result<std::shared_ptr<v1::Frame>> r) {
                           reply.finish(r, [out](const std::shared_ptr<v1::Frame>& f) {
                             out->Swap(f.get());
                           });
                         }, std::move(cancelled));
    return grpc::Status::OK;
  });
}

ModelerService::Unary* ModelerService::Pick(Ctx* ctx, const v1::PickRequest* req,
                                            v1::PickResponse* out) {
  return deferred(auth_, ctx, [&](const Reply& reply) -> Status {
    auto done = [reply, out](Result<PickResult> r) {
      reply.finish(r, [out](const PickResult& p) {
        out->set_node_id(p.node);
        vec_to_proto(p.position, out->mutable_position());
        out->set_depth(p.depth);
        out->set_scene_revision(p.scene_revision);
        out->set_camera_index(p.cell);
      });
    };
    if (req->viewer_id() != 0) {
      engine_.pick_viewer(req->viewer_id(), int(req->x()), int(req->y()), req->select(),
                          std::move(done));
      return {};
    }
    if (Status st = check_image_size(req->width(), req->height(), "pick image"); !st.ok()) {
      return st;
    }
    Result<scene::Camera> camera = request_camera(*req);
    if (!camera.ok()) return camera.status();
    if (req->x() >= req->width() || req->y() >= req->height()) {
      return Status::invalid("pixel (" + std::to_string(req->x()) + ", " +
                             std::to_string(req->y()) + ") is outside the " +
                             std::to_string(req->width()) + "x" + std::to_string(req->height()) +
                             " image");
    }
    engine_.pick_camera(camera.value(), int(req->width()), int(req->height()), int(req->x()),
                        int(req->y()), std::move(done));
    return {};
  });
}

ModelerService::Unary* ModelerService::Manipulate(Ctx* ctx, const v1::ManipulateRequest* req,
                                                  v1::ManipulateResponse* out) {
  return deferred(auth_, ctx, [&](const Reply& reply) -> Status {
    using Phase = RenderEngine::Phase;
    Phase phase;
    switch (req->phase()) {
      case v1::ManipulateRequest::HOVER: phase = Phase::kHover; break;
      case v1::ManipulateRequest::BEGIN: phase = Phase::kBegin; break;
      case v1::ManipulateRequest::DRAG: phase = Phase::kDrag; break;
      case v1::ManipulateRequest::END: phase = Phase::kEnd; break;
      case v1::ManipulateRequest::CANCEL: phase = Phase::kCancel; break;
      default:
        return Status::invalid("unknown manipulate phase " + std::to_string(int(req->phase())));
    }
    Result<scene::Handle> handle = handle_from_proto(req->handle());
    if (!handle.ok()) return handle.status();
    engine_.manipulate(req->viewer_id(), phase, req->x(), req->y(), uint32_t(handle.value()),
                       [reply, out](Result<RenderEngine::ManipulateResult> r) {
      reply.finish(r, [out](const RenderEngine::ManipulateResult& m) {
        out->set_handle(to_proto(scene::Handle(m.handle)));
        out->set_node_id(m.node);
        out->set_revision(m.revision);
        vec_to_proto(m.translation, out->mutable_translation());
        for (int i = 0; i < 4; ++i) out->add_rotation(m.rotation[i]);
        vec_to_proto(m.scale, out->mutable_scale());
        out->set_angle_degrees(m.angle_degrees);
        out->set_factor(m.factor);
        vec_to_proto(m.center, out->mutable_center());
      });
    });
    return {};
  });
}

ModelerService::Unary* ModelerService::GetShader(Ctx* ctx, const v1::GetShaderRequest*,
                                                 v1::ShaderInfo* out) {
  return deferred(auth_, ctx, [&](const Reply& reply) -> Status {
    engine_.current_shader([this, reply, out](RenderEngine::ShaderState st) {
      to_proto(engine_, st, out);
      reply.finish(grpc::Status::OK);
    });
    return {};
  });
}

ModelerService::Unary* ModelerService::SetCustomShader(Ctx* ctx,
                                                       const v1::SetCustomShaderRequest* req,
                                                       v1::SetCustomShaderResponse* out) {
  return deferred(auth_, ctx, [&](const Reply& reply) {
    if (!engine_.options().allow_custom_shaders) {
      return grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                          "custom shaders are off: start dfm-server with "
                          "--allow-custom-shaders to allow them");
    }
    if (req->source().empty()) return invalid("source is empty");
    if (req->source().size() > codegen::kMaxCustomShaderBytes) {
      return invalid("source is " + std::to_string(req->source().size()) +
                     " bytes; the limit is " + std::to_string(codegen::kMaxCustomShaderBytes));
    }
    engine_.set_custom_shader(req->source(), req->topology_revision(),
                              [this, reply, out](RenderEngine::CustomShaderResult r) {
      if (!r.status.ok()) return reply.finish(r.status);
      out->set_ok(r.ok);
      out->set_log(r.log);
      for (const codegen::ShaderDiagnostic& d : r.diagnostics) {
        v1::ShaderDiagnostic* p = out->add_diagnostics();
        p->set_line(uint32_t(std::max(d.line, 0)));
        p->set_column(uint32_t(std::max(d.column, 0)));
        p->set_severity(d.severity);
        p->set_message(d.message);
      }
      to_proto(engine_, engine_.shader_state(), out->mutable_shader());
      reply.finish(grpc::Status::OK);
    });
    return grpc::Status::OK;
  });
}

ModelerService::Unary* ModelerService::RegenerateShader(Ctx* ctx,
                                                        const v1::RegenerateShaderRequest*,
                                                        v1::ShaderInfo* out) {
  return deferred(auth_, ctx, [&](const Reply& reply) {
    engine_.regenerate_shader([this, reply, out] {
      to_proto(engine_, engine_.shader_state(), out);
      reply.finish(grpc::Status::OK);
    });
    return grpc::Status::OK;
  });
}

}  // namespace dfm::rpc
