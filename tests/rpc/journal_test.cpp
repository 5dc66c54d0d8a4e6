// dfm-server's state directory against real processes: kill -9 in the middle of a stream
// of acknowledged edits, a torn journal tail and a damaged snapshot, a clean SIGTERM,
// --no-state, and the per-user default directory.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include "rpc/rpc_test_util.h"
#include "scene/serialization.h"

namespace dfm::rpc {
namespace {

namespace fs = std::filesystem;
using test_util::connect;
using test_util::start_server;
using test_util::Stub;

struct TempDir {
  TempDir() {
    char tmpl[] = "/tmp/dfm-journal-it-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string path;
};

v1::Scene get_scene(Stub& stub) {
  grpc::ClientContext ctx;
  v1::Scene out;
  const grpc::Status st = stub.GetScene(&ctx, v1::GetSceneRequest(), &out);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return out;
}

// Adds a sphere named `name`; the revision, or 0 when the call failed.
uint64_t add_sphere(Stub& stub, const std::string& name, float radius, int deadline_ms = 10000) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(deadline_ms));
  v1::AddNodeRequest req;
  req.set_kind_name("sphere");
  req.set_index(-1);
  req.set_name(name);
  v1::Param* p = req.add_params();
  p->set_name("radius");
  p->add_value(radius);
  v1::AddNodeResponse resp;
  return stub.AddNode(&ctx, req, &resp).ok() ? resp.revision() : 0;
}

std::map<std::string, float> sphere_radii(const v1::Scene& scene) {
  std::map<std::string, float> out;
  for (const v1::Node& n : scene.nodes())
    for (const v1::Param& p : n.params())
      if (n.kind_name() == "sphere" && p.name() == "radius" && p.value_size() == 1) out[n.name()] = p.value(0);
  return out;
}

bool saved_scene_loads(Stub& stub) {
  return scene::parse_scene_json(test_util::save(stub)).ok();
}

std::vector<std::string> state_args(const std::string& dir, int compact_records = 16) {
  return {"--state-dir", dir, "--state-compact-records", std::to_string(compact_records)};
}

// (a) kill -9 at random moments during a stream of acknowledged edits.
TEST(Journal, KillNineLosesNoAcknowledgedEdit) {
  TempDir dir;
  std::mt19937 rng(20261219);
  struct Acked {
    std::string name;
    float radius;
  };
  std::vector<Acked> all_acked;
  uint64_t last_acked_revision = 0;
  for (int round = 0; round < 20; ++round) {
    auto server = start_server(state_args(dir.path));
    ASSERT_TRUE(server);
    auto stub = connect(server->address());
    // Everything acknowledged before is there, and the revision went on.
    const v1::Scene before = get_scene(*stub);
    const auto radii = sphere_radii(before);
    for (const Acked& a : all_acked) {
      auto it = radii.find(a.name);
      ASSERT_NE(it, radii.end()) << "round " << round << ": acknowledged " << a.name << " is lost\n"
                                 << server->stderr_text();
      EXPECT_EQ(it->second, a.radius) << a.name;
    }
    EXPECT_GE(before.revision(), last_acked_revision) << server->stderr_text();
    EXPECT_TRUE(saved_scene_loads(*stub));

    // A client streams edits; once `kill_after` of them are acknowledged, kill -9 lands
    // while the next ones are in flight.
    const size_t kill_after = 1 + rng() % 40;
    std::mutex m;
    std::condition_variable cv;
    std::vector<Acked> acked;
    std::vector<uint64_t> revisions;
    std::thread client([&] {
      auto own = connect(server->address());
      for (int n = 0;; ++n) {
        const std::string name = "r" + std::to_string(round) + "-" + std::to_string(n);
        const float radius = 0.01f * float(1 + (round * 37 + n) % 90);
        const uint64_t revision = add_sphere(*own, name, radius, 5000);
        std::lock_guard<std::mutex> lock(m);
        if (!revision) break;
        acked.push_back({name, radius});
        revisions.push_back(revision);
        cv.notify_all();
      }
      cv.notify_all();
    });
    {
      std::unique_lock<std::mutex> lock(m);
      ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(60), [&] { return acked.size() >= kill_after; }))
          << server->stderr_text();
    }
    ASSERT_EQ(::kill(server->pid(), SIGKILL), 0);
    client.join();
    server->stop(1000);  // reaps it
    for (size_t i = 1; i < revisions.size(); ++i) EXPECT_GT(revisions[i], revisions[i - 1]);
    all_acked.insert(all_acked.end(), acked.begin(), acked.end());
    if (!revisions.empty()) last_acked_revision = revisions.back();
  }
  auto server = start_server(state_args(dir.path));
  ASSERT_TRUE(server);
  auto stub = connect(server->address());
  const auto radii = sphere_radii(get_scene(*stub));
  for (const Acked& a : all_acked) EXPECT_EQ(radii.count(a.name), 1u) << a.name;
  EXPECT_TRUE(saved_scene_loads(*stub));
  const uint64_t next = add_sphere(*stub, "after", 0.5f);
  EXPECT_GT(next, last_acked_revision);
}

// The newest non-empty file named prefix* (a journal file cut after the last record is
// empty).
std::string newest(const std::string& dir, const std::string& prefix) {
  std::string best;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename();
    if (name.rfind(prefix, 0) == 0 && name.find(".tmp") == std::string::npos && name > best &&
        fs::file_size(e.path()) > 0)
      best = name;
  }
  return best;
}

// (b) A write cut short and a damaged snapshot: recovered from the older snapshot and the
// journal, with log lines naming what was dropped.
TEST(Journal, TornTailAndDamagedSnapshotAreRecovered) {
  TempDir dir;
  std::string before_last;
  uint64_t revision_before_last = 0;
  {
    auto server = start_server(state_args(dir.path, 8));
    ASSERT_TRUE(server);
    auto stub = connect(server->address());
    for (int i = 0; i < 40; ++i) ASSERT_NE(add_sphere(*stub, "s" + std::to_string(i), 0.3f), 0u);
    // Two snapshots besides the first (the compaction thread cuts them on its own).
    ASSERT_TRUE(test_util::eventually([&] {
      int n = 0;
      for (const auto& e : fs::directory_iterator(dir.path))
        n += e.path().filename().string().rfind("snapshot-", 0) == 0 &&
             e.path().extension() == ".dfm";
      return n >= 2 && newest(dir.path, "snapshot-") != "snapshot-00000000000000000000.dfm";
    }));
    before_last = test_util::save(*stub);
    revision_before_last = get_scene(*stub).revision();
    ASSERT_NE(add_sphere(*stub, "last", 0.4f), 0u);
    EXPECT_EQ(server->stop(), 0);
  }
  const std::string journal = newest(dir.path, "journal-");
  const std::string snapshot = newest(dir.path, "snapshot-");
  fs::resize_file(dir.path + "/" + journal, fs::file_size(dir.path + "/" + journal) - 5);
  {
    const std::string spath = dir.path + "/" + snapshot;
    std::fstream f(spath, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(long(fs::file_size(spath) / 2));
    f.put('#');
  }
  auto server = start_server(state_args(dir.path, 8));
  ASSERT_TRUE(server);
  auto stub = connect(server->address());
  const std::string log = server->stderr_text();
  EXPECT_NE(log.find("snapshot " + snapshot + " is damaged"), std::string::npos) << log;
  EXPECT_NE(log.find("falling back to the older snapshot"), std::string::npos) << log;
  EXPECT_NE(log.find(journal + ": a record cut short"), std::string::npos) << log;
  EXPECT_NE(log.find("dropped"), std::string::npos) << log;
  EXPECT_EQ(test_util::save(*stub), before_last);
  EXPECT_EQ(get_scene(*stub).revision(), revision_before_last);
  EXPECT_EQ(add_sphere(*stub, "next", 0.2f), revision_before_last + 1);
}

// (c) SIGTERM, then a restart: the scene, the revision and the undo history are kept.
TEST(Journal, CleanRestartKeepsSceneRevisionAndUndo) {
  TempDir dir;
  std::string saved;
  v1::Scene scene;
  {
    auto server = start_server(state_args(dir.path, 1000));
    ASSERT_TRUE(server);
    auto stub = connect(server->address());
    for (int i = 0; i < 100; ++i) ASSERT_NE(add_sphere(*stub, "c" + std::to_string(i), 0.05f + 0.01f * i), 0u);
    for (int i = 0; i < 3; ++i) {
      grpc::ClientContext ctx;
      v1::UndoResponse resp;
      ASSERT_TRUE(stub->Undo(&ctx, v1::UndoRequest(), &resp).ok());
    }
    saved = test_util::save(*stub);
    scene = get_scene(*stub);
    EXPECT_EQ(server->stop(), 0);
  }
  auto server = start_server(state_args(dir.path, 1000));
  ASSERT_TRUE(server);
  auto stub = connect(server->address());
  EXPECT_EQ(test_util::save(*stub), saved);
  const v1::Scene back = get_scene(*stub);
  EXPECT_EQ(back.revision(), scene.revision());
  EXPECT_EQ(back.undo_label(), scene.undo_label());
  EXPECT_EQ(back.redo_label(), scene.redo_label());
  ASSERT_FALSE(back.redo_label().empty());
  grpc::ClientContext ctx;
  v1::UndoResponse resp;
  ASSERT_TRUE(stub->Redo(&ctx, v1::RedoRequest(), &resp).ok());
  EXPECT_EQ(resp.revision(), scene.revision() + 1);
  EXPECT_EQ(sphere_radii(get_scene(*stub)).count("c97"), 1u);
}

int free_port() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  if (s < 0 || ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &len) != 0)
    return 0;
  ::close(s);
  return ntohs(a.sin_port);
}

// Points XDG_STATE_HOME of this process (and so of the servers it starts) at a temporary
// directory for the test's life.
struct StateHome {
  StateHome() {
    const char* old = std::getenv("XDG_STATE_HOME");
    had = old != nullptr;
    if (had) saved = old;
    ::setenv("XDG_STATE_HOME", dir.path.c_str(), 1);
  }
  ~StateHome() {
    if (had) ::setenv("XDG_STATE_HOME", saved.c_str(), 1);
    else ::unsetenv("XDG_STATE_HOME");
  }
  TempDir dir;
  bool had = false;
  std::string saved;
};

// (d) --no-state keeps nothing and writes nothing.
TEST(Journal, NoStateKeepsNothing) {
  StateHome home;
  const int port = free_port();
  ASSERT_NE(port, 0);
  const std::vector<std::string> args{"--no-state", "--listen", "127.0.0.1:" + std::to_string(port)};
  {
    auto server = start_server(args);
    ASSERT_TRUE(server);
    auto stub = connect(server->address());
    ASSERT_NE(add_sphere(*stub, "gone", 0.3f), 0u);
    EXPECT_EQ(server->stop(), 0);
  }
  auto server = start_server(args);
  ASSERT_TRUE(server);
  auto stub = connect(server->address());
  EXPECT_EQ(sphere_radii(get_scene(*stub)).count("gone"), 0u);
  EXPECT_TRUE(fs::is_empty(home.dir.path));
}

// Without any state flag, a fixed address keeps its state under $XDG_STATE_HOME/dfm/.
TEST(Journal, DefaultStateDirectoryIsPerUserAndAddress) {
  StateHome home;
  const int port = free_port();
  ASSERT_NE(port, 0);
  const std::string listen = "127.0.0.1:" + std::to_string(port);
  {
    auto server = start_server({"--listen", listen}, /*default_state=*/true);
    ASSERT_TRUE(server);
    auto stub = connect(server->address());
    ASSERT_NE(add_sphere(*stub, "kept", 0.3f), 0u);
    EXPECT_EQ(server->stop(), 0);
  }
  EXPECT_TRUE(fs::is_directory(home.dir.path + "/dfm/127.0.0.1_" + std::to_string(port)));
  auto server = start_server({"--listen", listen}, true);
  ASSERT_TRUE(server);
  auto stub = connect(server->address());
  EXPECT_EQ(sphere_radii(get_scene(*stub)).count("kept"), 1u);
  // A --scene file seeds only an empty state: the state wins, and the log says so.
  EXPECT_EQ(server->stop(), 0);
  const std::string scene_file = home.dir.path + "/one.json";
  std::ofstream(scene_file) << test_util::one_sphere_scene(0);
  auto again = start_server({"--listen", listen, "--scene", scene_file}, true);
  ASSERT_TRUE(again);
  auto stub2 = connect(again->address());
  EXPECT_EQ(sphere_radii(get_scene(*stub2)).count("kept"), 1u);
  EXPECT_NE(again->stderr_text().find("wins over --scene"), std::string::npos) << again->stderr_text();
  // A second server on the same state directory is refused.
  auto second = std::make_unique<ServerProcess>();
  std::string error;
  EXPECT_FALSE(second->start(DFM_SERVER_BINARY, {"--listen", "127.0.0.1:0", "--state-dir",
                                                 home.dir.path + "/dfm/127.0.0.1_" + std::to_string(port)},
                             &error, 20000));
  EXPECT_NE(error.find("in use by another dfm-server"), std::string::npos) << error;
}

// One server per port (issue 14): a second one on a taken port exits with a message that
// names the port, even with a state of its own, instead of sharing the port.
TEST(OneServerPerPort, ASecondServerOnATakenPortIsAStartupError) {
  auto first = start_server({"--listen", "127.0.0.1:0", "--no-state"}, true);
  ASSERT_TRUE(first);
  auto second = std::make_unique<ServerProcess>();
  std::string error;
  EXPECT_FALSE(second->start(DFM_SERVER_BINARY, {"--listen", first->address(), "--no-state"},
                             &error, 20000));
  EXPECT_NE(error.find("cannot listen on " + first->address()), std::string::npos) << error;
  EXPECT_NE(error.find("port is taken"), std::string::npos) << error;
  // The first server still answers.
  auto stub = connect(first->address());
  EXPECT_GT(test_util::info(*stub).scene_revision(), 0u);
}

}  // namespace
}  // namespace dfm::rpc
