// Edits per second with and without the journal (issue 14 item 1). Starts dfm-server twice
// on the demo scene, with --no-state and with --state-dir (a temporary directory, or DIR:
// put it on the disk you care about, fsync cost is the disk's), and sends SetParams edits
// as fast as their calls return from 1 and from 8 concurrent clients for --seconds each.
// With 8 clients edits wait for their fsync together (group commit). Prints numbers;
// asserts nothing.
//
//   build/bench/journal_bench [--server PATH] [--seconds S] [--state-dir DIR]
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "dfm.grpc.pb.h"
#include "rpc/server_process.h"

namespace {

using Clock = std::chrono::steady_clock;

std::unique_ptr<dfm::v1::Modeler::Stub> connect(const std::string& address, int serial) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  args.SetInt("dfm.bench.client", serial);  // one connection per client
  return dfm::v1::Modeler::NewStub(
      grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args));
}

// A sphere of the scene to edit.
uint32_t first_sphere(dfm::v1::Modeler::Stub& stub) {
  grpc::ClientContext ctx;
  dfm::v1::Scene scene;
  if (!stub.GetScene(&ctx, dfm::v1::GetSceneRequest(), &scene).ok()) return 0;
  for (const auto& n : scene.nodes())
    if (n.kind_name() == "sphere") return n.id();
  return 0;
}

double edits_per_second(const std::string& address, int clients, double seconds) {
  auto probe = connect(address, 1000);
  const uint32_t sphere = first_sphere(*probe);
  if (!sphere) return -1;
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> edits{0}, failures{0};
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      auto stub = connect(address, c + 1);
      for (uint64_t i = 0; !stop.load(); ++i) {
        grpc::ClientContext ctx;
        dfm::v1::SetParamsRequest req;
        req.set_id(sphere);
        auto* p = req.add_params();
        p->set_name("radius");
        p->add_value(0.5f + 0.001f * float(i % 500));
        dfm::v1::EditResponse resp;
        if (stub->SetParams(&ctx, req, &resp).ok()) edits.fetch_add(1);
        else failures.fetch_add(1);
      }
    });
  }
  const auto start = Clock::now();
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));  // the window (a bench)
  stop = true;
  for (auto& t : threads) t.join();
  const double s = std::chrono::duration<double>(Clock::now() - start).count();
  if (failures) std::printf("    (%llu calls failed)\n", (unsigned long long)failures.load());
  return double(edits.load()) / s;
}

}  // namespace

int main(int argc, char** argv) {
  std::string server = DFM_SERVER_BINARY;
  std::string state_dir;
  double seconds = 3;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--server" && i + 1 < argc) server = argv[++i];
    else if (a == "--seconds" && i + 1 < argc) seconds = std::atof(argv[++i]);
    else if (a == "--state-dir" && i + 1 < argc) state_dir = argv[++i];
    else {
      std::fprintf(stderr, "usage: journal_bench [--server PATH] [--seconds S] [--state-dir DIR]\n");
      return 2;
    }
  }
  bool temporary = false;
  if (state_dir.empty()) {
    char tmpl[] = "/tmp/dfm-journal-bench-XXXXXX";
    if (!mkdtemp(tmpl)) return 1;
    state_dir = tmpl;
    temporary = true;
  }
  std::printf("journal_bench: SetParams edits/s over loopback gRPC, %.1f s per figure; state in %s\n",
              seconds, state_dir.c_str());
  struct Mode {
    const char* label;
    std::vector<std::string> args;
  };
  const Mode modes[] = {
      {"--no-state          ", {"--no-state"}},
      {"--state-dir (fsync) ", {"--state-dir", state_dir}},
  };
  for (const Mode& m : modes) {
    dfm::rpc::ServerProcess process;
    std::vector<std::string> args{"--listen", "127.0.0.1:0"};
    args.insert(args.end(), m.args.begin(), m.args.end());
    std::string error;
    if (!process.start(server, args, &error)) {
      std::fprintf(stderr, "journal_bench: cannot start %s: %s\n", server.c_str(), error.c_str());
      return 1;
    }
    for (int clients : {1, 8}) {
      const double rate = edits_per_second(process.address(), clients, seconds);
      std::printf("  %s %d client%s: %8.0f edits/s\n", m.label, clients, clients > 1 ? "s" : " ", rate);
      std::fflush(stdout);
    }
    process.stop();
  }
  if (temporary) std::filesystem::remove_all(state_dir);
  return 0;
}
