// dfm-test-viewer ADDRESS: opens a viewer, subscribes to its frames, prints "streaming"
// after the first frame and keeps reading until killed. The integration tests kill it
// with SIGKILL mid-stream to check that the server releases what it held.
#include <grpcpp/grpcpp.h>

#include <cstdio>

#include "dfm.grpc.pb.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: dfm-test-viewer ADDRESS\n");
    return 2;
  }
  auto stub = dfm::v1::Modeler::NewStub(
      grpc::CreateChannel(argv[1], grpc::InsecureChannelCredentials()));
  grpc::ClientContext open_ctx;
  dfm::v1::OpenViewerRequest open;
  open.set_width(160);
  open.set_height(120);
  open.set_client_name("dfm-test-viewer");
  dfm::v1::ViewerState viewer;
  if (grpc::Status st = stub->OpenViewer(&open_ctx, open, &viewer); !st.ok()) {
    std::fprintf(stderr, "OpenViewer: %s\n", st.error_message().c_str());
    return 1;
  }
  grpc::ClientContext ctx;
  dfm::v1::SubscribeFramesRequest req;
  req.set_viewer_id(viewer.viewer_id());
  auto reader = stub->SubscribeFrames(&ctx, req);
  dfm::v1::Frame frame;
  bool first = true;
  while (reader->Read(&frame)) {
    if (first) {
      std::printf("streaming viewer %u\n", viewer.viewer_id());
      std::fflush(stdout);
      first = false;
    }
  }
  return 0;
}
