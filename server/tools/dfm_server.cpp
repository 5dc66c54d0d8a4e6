// dfm-server: the headless daemon (DESIGN.md "Contracts"). Owns the one scene, renders
// frames for every viewer on one GL thread and serves proto/dfm.proto over gRPC, with the
// gRPC health checking and reflection services beside it.
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>

#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>

#include "rpc/journal.h"
#include "rpc/modeler_service.h"
#include "rpc/render_engine.h"
#include "rpc/scene_host.h"
#include "rpc/viewer_session.h"
#include "scene/demo_scene.h"
#include "scene/serialization.h"

namespace {

void usage(FILE* out) {
  std::fprintf(out,
      "usage: dfm-server [--listen HOST:PORT] [--backend B] [--scene FILE]\n"
      "                  [--token-file FILE] [--tls-cert FILE --tls-key FILE | --insecure]\n"
      "                  [--state-dir DIR | --no-state]\n"
      "Serves one scene to every client over gRPC (proto/dfm.proto).\n"
      "  --listen HOST:PORT   address to listen on (default 127.0.0.1:50051; port 0 picks a\n"
      "                       free port). A non-loopback address requires a token and\n"
      "                       TLS (or --insecure)\n"
      "  --backend B          GL backend: auto|egl|egl-device|egl-surfaceless|osmesa\n"
      "                       (default auto: EGL device, EGL surfaceless, OSMesa)\n"
      "  --scene FILE         scene to start an empty state with (default: the built-in\n"
      "                       demo scene); a state already in the state directory wins\n"
      "  --state-dir DIR      keep the scene in DIR: every edit is journaled (fsync'd before\n"
      "                       it is acknowledged) and restored on the next start, with its\n"
      "                       revision and undo history (default: $XDG_STATE_HOME, else\n"
      "                       ~/.local/state, /dfm/<listen address>; none for port 0)\n"
      "  --no-state           keep nothing: the scene lasts as long as the process\n"
      "  --state-compact-records N\n"
      "                       cut a snapshot every N journal records (default 4096)\n"
      "  --token-file FILE    clients must send the first line of FILE as call metadata\n"
      "                       'dfm-token'; the environment variable DFM_TOKEN does the same\n"
      "  --token T            the same with T itself, which every user of this machine can\n"
      "                       read in ps: prefer --token-file or DFM_TOKEN\n"
      "  --tls-cert FILE      serve TLS with this PEM certificate (chain); needs --tls-key\n"
      "  --tls-key FILE       the PEM private key of --tls-cert\n"
      "  --insecure           allow a non-loopback address without TLS (the token and every\n"
      "                       scene travel in clear text: use a trusted network or a tunnel)\n"
      "  --encoder-threads N  threads encoding frames (default 2)\n"
      "  --still-budget STEPS the most ray-marching steps one RenderImage may cost (pixels x\n"
      "                       supersample^2 x (steps + shadow steps x lights + AO samples));\n"
      "                       dearer stills are refused (RESOURCE_EXHAUSTED). 0: no limit.\n"
      "                       Default 3.2e10, a 4096x4096 demo still at 2x2 supersampling\n"
      "  --viewer-timeout S   close viewers with no stream and no call for S seconds (60)\n"
      "  --allow-custom-shaders\n"
      "                       let clients replace the generated fragment shader with their\n"
      "                       own (SetCustomShader; refused with PERMISSION_DENIED without)\n"
      "  --frame-budget-ms MS while a custom shader serves, cut a frame short after MS\n"
      "                       milliseconds of ray marching (default 1000)\n"
      "  -h, --help           this text\n"
      "Once ready it prints 'dfm-server: listening on HOST:PORT' on stdout.\n");
}

bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "[::1]" || host == "::1" || host.rfind("127.", 0) == 0;
}

// The whole of a small file (certificates, keys, tokens); false with the reason.
bool read_small_file(const std::string& path, std::string* text, std::string* error) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    *error = "cannot read " + path + ": " + std::strerror(errno);
    return false;
  }
  std::stringstream s;
  s << f.rdbuf();
  *text = s.str();
  if (text->size() > (1u << 20)) {
    *error = path + " is over 1 MiB: not a certificate, key or token";
    return false;
  }
  return true;
}

// A token file holds the token on its first line; the line end and trailing blanks are
// not part of it (editors add a newline).
std::string first_line(const std::string& text) {
  std::string line = text.substr(0, text.find('\n'));
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t'))
    line.pop_back();
  return line;
}

bool split_address(const std::string& address, std::string* host, int* port) {
  const size_t colon = address.rfind(':');
  if (colon == std::string::npos || colon == 0) return false;
  *host = address.substr(0, colon);
  const std::string p = address.substr(colon + 1);
  char* end = nullptr;
  const long v = std::strtol(p.c_str(), &end, 10);
  if (p.empty() || *end || v < 0 || v > 65535) return false;
  *port = int(v);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::string listen = "127.0.0.1:50051";
  std::string backend_name = "auto";
  std::string scene_path;
  std::string token = std::getenv("DFM_TOKEN") ? std::getenv("DFM_TOKEN") : "";
  int encoder_threads = 2;
  uint64_t still_budget = dfm::rpc::RenderEngine::Options{}.still_step_budget;
  int viewer_timeout_s = 60;
  bool allow_custom_shaders = false;
  double frame_budget_ms = 1000;
  std::string state_dir;
  bool no_state = false;
  long compact_records = 4096;
  std::string tls_cert_path, tls_key_path;
  bool insecure = false;
  bool token_on_command_line = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "dfm-server: %s needs a value\n", name);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      usage(stdout);
      return 0;
    } else if (a == "--listen") {
      listen = value("--listen");
    } else if (a == "--backend") {
      backend_name = value("--backend");
    } else if (a == "--scene") {
      scene_path = value("--scene");
    } else if (a == "--state-dir") {
      state_dir = value("--state-dir");
      if (state_dir.empty()) {
        std::fprintf(stderr, "dfm-server: --state-dir needs a directory\n");
        return 2;
      }
    } else if (a == "--no-state") {
      no_state = true;
    } else if (a == "--state-compact-records") {
      compact_records = std::atol(value("--state-compact-records"));
      if (compact_records < 1) {
        std::fprintf(stderr, "dfm-server: --state-compact-records must be at least 1\n");
        return 2;
      }
    } else if (a == "--token") {
      token = value("--token");
      token_on_command_line = true;
    } else if (a == "--token-file") {
      const std::string path = value("--token-file");
      std::string text, error;
      if (!read_small_file(path, &text, &error)) {
        std::fprintf(stderr, "dfm-server: --token-file: %s\n", error.c_str());
        return 2;
      }
      token = first_line(text);
      if (token.empty()) {
        std::fprintf(stderr, "dfm-server: --token-file %s: the first line is empty\n", path.c_str());
        return 2;
      }
      token_on_command_line = false;
    } else if (a == "--tls-cert") {
      tls_cert_path = value("--tls-cert");
    } else if (a == "--tls-key") {
      tls_key_path = value("--tls-key");
    } else if (a == "--insecure") {
      insecure = true;
    } else if (a == "--encoder-threads") {
      encoder_threads = std::atoi(value("--encoder-threads"));
      if (encoder_threads < 1 || encoder_threads > 64) {
        std::fprintf(stderr, "dfm-server: --encoder-threads must be in [1, 64]\n");
        return 2;
      }
    } else if (a == "--still-budget") {
      const char* text = value("--still-budget");
      char* end = nullptr;
      errno = 0;
      const double steps = std::strtod(text, &end);
      if (end == text || *end != '\0' || errno != 0 || !(steps >= 0.0) || steps > 1e18) {
        std::fprintf(stderr, "dfm-server: --still-budget takes a number of steps in [0, 1e18], not '%s'\n", text);
        return 2;
      }
      still_budget = uint64_t(steps);
    } else if (a == "--viewer-timeout") {
      viewer_timeout_s = std::atoi(value("--viewer-timeout"));
      if (viewer_timeout_s < 1) {
        std::fprintf(stderr, "dfm-server: --viewer-timeout must be at least 1 second\n");
        return 2;
      }
    } else if (a == "--allow-custom-shaders") {
      allow_custom_shaders = true;
    } else if (a == "--frame-budget-ms") {
      frame_budget_ms = std::atof(value("--frame-budget-ms"));
      if (!(frame_budget_ms >= 1 && frame_budget_ms <= 600000)) {
        std::fprintf(stderr, "dfm-server: --frame-budget-ms must be in [1, 600000]\n");
        return 2;
      }
    } else {
      std::fprintf(stderr, "dfm-server: unknown argument '%s'\n", a.c_str());
      usage(stderr);
      return 2;
    }
  }

  std::string host;
  int port = 0;
  if (!split_address(listen, &host, &port)) {
    std::fprintf(stderr, "dfm-server: --listen wants HOST:PORT, got '%s'\n", listen.c_str());
    return 2;
  }
  if (token_on_command_line)
    std::fprintf(stderr,
                 "dfm-server: warning: --token puts the token in the process list (ps) for "
                 "every user of this machine; use --token-file FILE or DFM_TOKEN instead\n");
  if (tls_cert_path.empty() != tls_key_path.empty()) {
    std::fprintf(stderr, "dfm-server: --tls-cert and --tls-key go together (got only %s)\n",
                 tls_cert_path.empty() ? "--tls-key" : "--tls-cert");
    return 2;
  }
  const bool tls = !tls_cert_path.empty();
  // gRPC reads the PEM only when the port is bound, and then says no more than that the
  // port failed: read and sanity-check both files here, so the error names the file.
  grpc::SslServerCredentialsOptions::PemKeyCertPair tls_pair;
  if (tls) {
    std::string error;
    if (!read_small_file(tls_cert_path, &tls_pair.cert_chain, &error) ||
        !read_small_file(tls_key_path, &tls_pair.private_key, &error)) {
      std::fprintf(stderr, "dfm-server: %s\n", error.c_str());
      return 2;
    }
    if (tls_pair.cert_chain.find("-----BEGIN CERTIFICATE-----") == std::string::npos) {
      std::fprintf(stderr, "dfm-server: --tls-cert %s holds no PEM certificate\n", tls_cert_path.c_str());
      return 2;
    }
    if (tls_pair.private_key.find("PRIVATE KEY-----") == std::string::npos) {
      std::fprintf(stderr, "dfm-server: --tls-key %s holds no PEM private key\n", tls_key_path.c_str());
      return 2;
    }
  }
  if (!is_loopback(host)) {
    // Off loopback anyone who can reach the port could edit the scene (no token), or read
    // the token and every scene off the wire (no TLS).
    std::string missing;
    if (token.empty()) missing = "a token (--token-file FILE or DFM_TOKEN)";
    if (!tls && !insecure)
      missing += std::string(missing.empty() ? "" : " and ") +
                 "TLS (--tls-cert FILE --tls-key FILE; or --insecure to send the token and "
                 "scenes in clear text)";
    if (!missing.empty()) {
      std::fprintf(stderr,
                   "dfm-server: refusing to listen on %s, which is not loopback, without %s. "
                   "An SSH tunnel to a loopback server is the alternative (README.md, "
                   "\"Security\")\n",
                   listen.c_str(), missing.c_str());
      return 2;
    }
  }
  const auto backend = dfm::render::parse_backend_kind(backend_name);
  if (!backend) {
    std::fprintf(stderr, "dfm-server: unknown backend '%s'\n", backend_name.c_str());
    return 2;
  }

  dfm::scene::SceneGraph initial = dfm::scene::make_demo_scene();
  if (!scene_path.empty()) {
    std::ifstream f(scene_path, std::ios::binary);
    if (!f) {
      std::fprintf(stderr, "dfm-server: cannot read %s: %s\n", scene_path.c_str(), std::strerror(errno));
      return 2;
    }
    std::stringstream text;
    text << f.rdbuf();
    dfm::scene::Result<dfm::scene::SceneGraph> parsed = dfm::scene::parse_scene_json(text.str());
    if (!parsed.ok()) {
      std::fprintf(stderr, "dfm-server: %s: %s\n", scene_path.c_str(), parsed.status().message().c_str());
      return 2;
    }
    initial = std::move(parsed.value());
  }

  if (no_state && !state_dir.empty()) {
    std::fprintf(stderr, "dfm-server: --no-state and --state-dir exclude each other\n");
    return 2;
  }
  auto log = [](const std::string& line) { std::fprintf(stderr, "dfm-server: %s\n", line.c_str()); };
  if (no_state) {
    log("no state kept (--no-state): the scene lasts as long as this process");
  } else if (state_dir.empty() && port == 0) {
    // Port 0 is a new address every run (tests, benchmarks): nothing could find the state.
    log("no state kept: port 0 is a new address every run (give --state-dir DIR to keep it)");
  } else if (state_dir.empty()) {
    state_dir = dfm::rpc::journal::default_state_dir(listen);
    if (state_dir.empty()) log("no state kept: neither XDG_STATE_HOME nor HOME is set (give --state-dir DIR)");
  }
  std::unique_ptr<dfm::rpc::journal::StateDir> state;
  dfm::rpc::journal::Recovered recovered;
  if (!state_dir.empty()) {
    dfm::rpc::journal::Options options;
    options.dir = state_dir;
    options.compact_records = uint64_t(compact_records);
    auto opened = dfm::rpc::journal::StateDir::open(options, log);
    if (!opened.ok()) {
      std::fprintf(stderr, "dfm-server: %s\n", opened.status().message().c_str());
      return 1;
    }
    state = std::move(opened.value());
    auto found = state->recover([&initial] { return initial; });
    if (!found.ok()) {
      std::fprintf(stderr, "dfm-server: %s\n", found.status().message().c_str());
      return 1;
    }
    recovered = std::move(found.value());
    if (!recovered.fresh && !scene_path.empty())
      log("the state in " + state_dir + " wins over --scene " + scene_path +
          " (which seeds an empty state only; --no-state or a new --state-dir serves the file)");
    else if (recovered.fresh)
      log("state: " + state_dir + " starts with " + (scene_path.empty() ? std::string("the demo scene") : scene_path));
    initial = std::move(recovered.base);
  }

  // Signals are taken by one thread with sigwait, so no handler runs inside gRPC or GL.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  dfm::rpc::SceneHost scene_host(std::move(initial));
  // The journal's compaction thread reads the host: it stops before the host goes.
  struct CloseState {
    dfm::rpc::journal::StateDir* state;
    ~CloseState() {
      if (state) state->close();
    }
  } close_state{state.get()};
  if (state) {
    const size_t replayed = dfm::rpc::journal::replay(scene_host, recovered.records, log);
    if (replayed != recovered.records.size())
      log("state: " + std::to_string(recovered.records.size() - replayed) + " of " +
          std::to_string(recovered.records.size()) + " journal records did not replay as recorded");
    recovered.records.clear();
    scene_host.attach_journal(state.get());
    if (dfm::scene::Status st = state->start(recovered.next_sequence,
                                             [&scene_host](dfm::rpc::journal::Cut* cut) {
                                               return scene_host.cut_snapshot(cut);
                                             });
        !st.ok()) {
      std::fprintf(stderr, "dfm-server: %s\n", st.message().c_str());
      return 1;
    }
    // A group open when the last server stopped belonged to a viewer that is gone.
    scene_host.end_group({});
    log("state: serving revision " + std::to_string(scene_host.revision()) + " from " + state_dir);
  }
  dfm::rpc::ViewerRegistry viewers{std::chrono::seconds(viewer_timeout_s)};
  dfm::rpc::RenderEngine::Options engine_options;
  engine_options.backend = *backend;
  engine_options.encoder_threads = encoder_threads;
  engine_options.still_step_budget = still_budget;
  engine_options.allow_custom_shaders = allow_custom_shaders;
  engine_options.frame_budget_ms = frame_budget_ms;
  dfm::rpc::RenderEngine engine(scene_host, viewers, engine_options);
  viewers.set_on_changed([&engine] { engine.wake(); });
  viewers.set_on_closed([&scene_host](uint32_t id) { scene_host.viewer_closed(id); });
  std::string error;
  if (!engine.start(&error)) {
    std::fprintf(stderr, "dfm-server: no GL context: %s\n", error.c_str());
    return 1;
  }
  const dfm::rpc::EngineStats stats = engine.stats();
  std::fprintf(stderr, "dfm-server: rendering with %s on %s%s\n", stats.backend.c_str(),
               stats.gl_renderer.c_str(), stats.software ? " (software)" : "");

  dfm::rpc::ModelerService service(scene_host, viewers, engine, token);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int selected_port = 0;
  std::shared_ptr<grpc::ServerCredentials> credentials = grpc::InsecureServerCredentials();
  if (tls) {
    grpc::SslServerCredentialsOptions options(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
    options.pem_key_cert_pairs.push_back(tls_pair);
    credentials = grpc::SslServerCredentials(options);
  }
  builder.AddListeningPort(listen, credentials, &selected_port);
  builder.RegisterService(&service);
  builder.SetMaxReceiveMessageSize(int(dfm::rpc::kMaxMessageBytes));
  // Dead peers (a laptop that went to sleep) are found by keepalive pings and their
  // streams cancelled, which releases their viewers.
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 20000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 10000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 5000);
  // One server per port: with SO_REUSEPORT (gRPC's default on Linux) a second server on a
  // taken port starts too and the kernel splits new connections between two scenes.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || selected_port == 0) {
    std::fprintf(stderr,
                 "dfm-server: cannot listen on %s: the port is taken (another dfm-server?) "
                 "or the address is not one of this machine's; pick another with --listen%s\n",
                 listen.c_str(),
                 tls ? " (or gRPC refused the --tls-cert/--tls-key pair: does the key belong "
                       "to the certificate?)"
                     : "");
    return 1;
  }
  if (auto* health = server->GetHealthCheckService()) health->SetServingStatus(true);
  if (tls) std::fprintf(stderr, "dfm-server: serving TLS with %s\n", tls_cert_path.c_str());
  else if (!is_loopback(host))
    std::fprintf(stderr, "dfm-server: warning: --insecure: tokens and scenes travel in clear text\n");
  std::printf("dfm-server: listening on %s:%d\n", host.c_str(), selected_port);
  std::fflush(stdout);

  int signal_number = 0;
  sigwait(&signals, &signal_number);
  std::fprintf(stderr, "dfm-server: %s, shutting down\n", strsignal(signal_number));
  // The process is gone within 2 s of the signal whatever it is doing: a shader compile,
  // a CGAL mesh or a big render cannot be interrupted, so after kExitDeadline a watchdog
  // ends the process. That loses nothing acknowledged: an edit is acknowledged only once
  // its journal record is fsync'd, and a record cut short is dropped on recovery.
  constexpr auto kExitDeadline = std::chrono::milliseconds(1700);
  const auto signalled = std::chrono::steady_clock::now();
  std::mutex exit_mutex;
  std::condition_variable exit_cv;
  bool exited = false;
  std::thread watchdog([&] {
    std::unique_lock<std::mutex> lock(exit_mutex);
    if (exit_cv.wait_until(lock, signalled + kExitDeadline, [&] { return exited; })) return;
    std::fprintf(stderr,
                 "dfm-server: work still running %.1f s after the signal (a compile, a job or a "
                 "render); exiting now (every acknowledged edit is on disk)\n",
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count());
    std::fflush(stderr);
    std::_Exit(0);
  });
  // Calls still open after the grace time are cancelled: jobs see their cancel flag, and
  // frame streams end.
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(300));
  engine.stop();
  server->Wait();
  if (state) {
    state->close();
    log("state: journal closed");
  }
  {
    std::lock_guard<std::mutex> lock(exit_mutex);
    exited = true;
  }
  exit_cv.notify_all();
  watchdog.join();
  std::fprintf(stderr, "dfm-server: stopped %.2f s after the signal\n",
               std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count());
  // What is left (the service's job thread finishing a queued job) must not hold the exit
  // either: the scene and the journal are closed, nothing else needs an orderly end.
  std::fflush(stderr);
  std::fflush(stdout);
  std::_Exit(0);
}
