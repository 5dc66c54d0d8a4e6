// dfm-gui: the thin desktop client of dfm-server (client_gui/README.md).
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "app.h"

namespace {

void usage(FILE* out) {
  std::fprintf(out,
               "usage: dfm-gui [--server HOST:PORT] [--token T] [--ca-cert FILE] [--size WxH]\n"
               "               [--save-path FILE] [--script FILE|-]\n"
               "  --server HOST:PORT  the dfm-server to use (default 127.0.0.1:50051)\n"
               "  --token T           the server's token (also from $DFM_TOKEN, which ps does\n"
               "                      not show)\n"
               "  --ca-cert FILE      speak TLS, checking the server's certificate against\n"
               "                      this PEM file (its --tls-cert, or the CA that signed it)\n"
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
    } else if (a == "--ca-cert") {
      const char* path = value("--ca-cert");
      std::ifstream f(path, std::ios::binary);
      std::stringstream pem;
      pem << f.rdbuf();
      options.ca_cert_pem = pem.str();
      if (!f || options.ca_cert_pem.find("-----BEGIN CERTIFICATE-----") == std::string::npos) {
        std::fprintf(stderr, "dfm-gui: --ca-cert %s: %s\n", path,
                     f ? "holds no PEM certificate" : std::strerror(errno));
        return 2;
      }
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
  dfm::gui::App app(options);
  return app.run();
}
