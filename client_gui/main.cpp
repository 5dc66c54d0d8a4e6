// dfm-gui: the thin desktop client of dfm-server (client_gui/README.md).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "app.h"

namespace {

void usage(FILE* out) {
  std::fprintf(out,
               "usage: dfm-gui [--server HOST:PORT] [--token T] [--ca-cert FILE] [--size WxH]\n"
               "               [--save-path FILE] [--script FILE|-]\n"
               "  --server HOST:PORT  the dfm-server to use (default 127.0.0.1:50051)\n"
               "  --token T           the server's token (also from $DFM_TOKEN)\n"
               "  --ca-cert FILE      TLS: PEM of the server's certificate or its CA (default: plaintext;\n"
               "                      --cert is the same)\n"
               "  --size WxH          window size (default 1280x800)\n"
               "  --save-path FILE    where Ctrl+S saves the scene (default scene.json)\n"
               "  --script FILE|-     run scripted input (README.md, \"Scripts\"); - reads stdin\n");
}

bool parse_size(const char* s, int* w, int* h) {
  char* end = nullptr;
  const long a = std::strtol(s, &end, 10);
  if (!end || (*end != 'x' && *end != 'X')) return false;
  const long b = std::strtol(end + 1, &end, 10);
  if (!end || *end || a < 200 || b < 150 || a > 8192 || b > 8192) return false;
  *w = int(a);
  *h = int(b);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  dfm::gui::AppOptions options;
  if (const char* t = std::getenv("DFM_TOKEN")) options.token = t;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "dfm-gui: %s needs a value\n", name);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    } else if (a == "--server") {
      options.server = value("--server");
    } else if (a == "--token") {
      options.token = value("--token");
    } else if (a == "--ca-cert" || a == "--cert") {
      options.certificate = value(a.c_str());
    } else if (a == "--script") {
      options.script = value("--script");
    } else if (a == "--save-path") {
      options.save_path = value("--save-path");
    } else if (a == "--size") {
      if (!parse_size(value("--size"), &options.width, &options.height)) {
        std::fprintf(stderr, "dfm-gui: --size takes WxH, e.g. 1280x800 (at least 200x150)\n");
        return 2;
      }
    } else {
      std::fprintf(stderr, "dfm-gui: unknown option %s\n", a.c_str());
      usage(stderr);
      return 2;
    }
  }
  if (const std::string bad = dfm::gui::check_address(options.server); !bad.empty()) {
    std::fprintf(stderr, "dfm-gui: --server: %s\n", bad.c_str());
    return 2;
  }
  dfm::gui::App app(options);
  return app.run();
}
