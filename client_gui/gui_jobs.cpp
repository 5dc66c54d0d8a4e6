#include "gui_jobs.h"

#include <cstdio>
#include <fstream>
#include <sstream>

#include <grpcpp/grpcpp.h>

namespace dfm::gui {

MeshJob::~MeshJob() {
  cancel();
  if (thread_.joinable()) thread_.join();
}

void MeshJob::cancel() {
  cancelled_ = true;
  std::lock_guard<std::mutex> lock(mutex_);
  if (ctx_) ctx_->TryCancel();
}

void MeshJob::post(std::function<void(JobState&)> change) {
  connection_.post_ui([this, change = std::move(change)] { change(state_); });
}

void MeshJob::launch(std::function<void(v1::Modeler::Stub&, grpc::ClientContext&)> body) {
  if (state_.running) return;
  if (thread_.joinable()) thread_.join();
  state_ = JobState{};
  state_.running = true;
  state_.stage = "starting";
  cancelled_ = false;
  const std::string address = connection_.address();
  const std::string token = connection_.token();
  thread_ = std::thread([this, address, token, credentials = connection_.credentials(),
                         body = std::move(body)] {
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(64 << 20);
    auto stub = v1::Modeler::NewStub(
        grpc::CreateCustomChannel(address, credentials, args));
    grpc::ClientContext ctx;
    if (!token.empty()) ctx.AddMetadata("dfm-token", token);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ctx_ = &ctx;
    }
    if (!cancelled_) body(*stub, ctx);
    std::lock_guard<std::mutex> lock(mutex_);
    ctx_ = nullptr;
  });
}

grpc::Status MeshJob::read_job(std::unique_ptr<grpc::ClientReader<v1::JobUpdate>> reader,
                               v1::JobUpdate* done, bool* have_done, std::string* data) {
  v1::JobUpdate u;
  while (reader->Read(&u)) {
    if (u.done()) {  // the result, then (exports) the file's chunks
      if (!*have_done) {
        *done = u;
        *have_done = true;
      } else {
        *data += u.data();
      }
      continue;
    }
    const float p = u.progress();
    const std::string stage = u.stage();
    post([p, stage](JobState& s) {
      s.progress = p;
      s.stage = stage;
    });
  }
  return reader->Finish();
}

void MeshJob::start_export(v1::ExportMeshRequest request, std::string path) {
  launch([this, request = std::move(request), path = std::move(path)](v1::Modeler::Stub& stub,
                                                                       grpc::ClientContext& ctx) {
    v1::JobUpdate done;
    bool have_done = false;
    std::string data;
    const grpc::Status st = read_job(stub.ExportMesh(&ctx, request), &done, &have_done, &data);
    std::string text;
    bool error = !st.ok() || !have_done;
    if (!error) {
      FILE* f = std::fopen(path.c_str(), "wb");
      error = !f || std::fwrite(data.data(), 1, data.size(), f) != data.size();
      if (f && std::fclose(f) != 0) error = true;
      if (error) {
        text = "cannot write " + path;
      } else {
        const v1::MeshReport& r = done.report();
        char line[400];
        std::snprintf(line, sizeof line,
                      "wrote %s (%zu bytes): %llu vertices, %llu faces, %llu components, %s, %s, %s; "
                      "max |d| at vertices %.2g, at face centres %.2g; %.2f s",
                      path.c_str(), data.size(), static_cast<unsigned long long>(r.vertices()),
                      static_cast<unsigned long long>(r.faces()),
                      static_cast<unsigned long long>(r.components()),
                      r.closed() ? "closed" : "open", r.manifold() ? "manifold" : "non-manifold",
                      r.self_intersecting() ? "self-intersecting" : "no self-intersections",
                      r.max_vertex_error(), r.max_face_center_error(), r.seconds());
        text = line;
      }
    } else {
      text = st.error_code() == grpc::StatusCode::CANCELLED ? "export cancelled"
                                                           : "export failed: " + describe_status(st);
    }
    post([text, error](JobState& s) {
      s.running = false;
      s.progress = error ? s.progress : 1.0f;
      s.result = text;
      s.error = error;
    });
  });
}

void MeshJob::start_import(std::string path, v1::ImportMeshRequest request) {
  launch([this, path = std::move(path), request = std::move(request)](v1::Modeler::Stub& stub,
                                                                       grpc::ClientContext& ctx) mutable {
    auto fail = [this](const std::string& text) {
      post([text](JobState& s) {
        s.running = false;
        s.result = text;
        s.error = true;
      });
    };
    std::ifstream in(path, std::ios::binary);
    if (!in) return fail("cannot read " + path);
    std::ostringstream buf;
    buf << in.rdbuf();
    const std::string bytes = buf.str();
    post([](JobState& s) { s.stage = "uploading"; });
    v1::BeginUploadRequest begin;
    begin.set_file_name(path.substr(path.find_last_of('/') + 1));
    begin.set_total_bytes(bytes.size());
    v1::BeginUploadResponse up;
    {
      grpc::ClientContext c;
      if (!connection_.token().empty()) c.AddMetadata("dfm-token", connection_.token());
      const grpc::Status st = stub.BeginUpload(&c, begin, &up);
      if (!st.ok()) return fail("import failed: " + describe_status(st));
    }
    constexpr size_t kChunk = size_t(4) << 20;
    for (size_t at = 0; at < bytes.size(); at += kChunk) {
      if (cancelled_) return fail("import cancelled");
      v1::UploadChunkRequest chunk;
      chunk.set_upload_id(up.upload_id());
      chunk.set_offset(at);
      chunk.set_data(bytes.substr(at, kChunk));
      v1::UploadChunkResponse got;
      grpc::ClientContext c;
      if (!connection_.token().empty()) c.AddMetadata("dfm-token", connection_.token());
      const grpc::Status st = stub.UploadChunk(&c, chunk, &got);
      if (!st.ok()) return fail("upload failed: " + describe_status(st));
      const float p = float(at + chunk.data().size()) / float(bytes.size());
      post([p](JobState& s) {
        s.stage = "uploading";
        s.progress = p;
      });
    }
    request.set_upload_id(up.upload_id());
    v1::JobUpdate done;
    bool have_done = false;
    std::string data;
    const grpc::Status st = read_job(stub.ImportMesh(&ctx, request), &done, &have_done, &data);
    if (!st.ok() || !have_done) {
      return fail(st.error_code() == grpc::StatusCode::CANCELLED ? "import cancelled"
                                                                 : "import failed: " + describe_status(st));
    }
    char line[300];
    std::snprintf(line, sizeof line, "imported node %u: a %ux%ux%u grid, %.1f MB, in %.1f s", done.node_id(),
                  done.grid_size_size() > 0 ? done.grid_size(0) : 0, done.grid_size_size() > 1 ? done.grid_size(1) : 0,
                  done.grid_size_size() > 2 ? done.grid_size(2) : 0, double(done.grid_bytes()) / 1e6,
                  done.report().seconds());
    const std::string text = line;
    post([text](JobState& s) {
      s.running = false;
      s.progress = 1.0f;
      s.result = text;
      s.error = false;
    });
  });
}

}  // namespace dfm::gui
