// The custom-shader guard and the compile-log parser (codegen/custom_shader.h).
#include "codegen/custom_shader.h"

#include <gtest/gtest.h>

#include <sstream>

namespace dfm::codegen {
namespace {

std::string line_n(const std::string& s, int n) {
  std::istringstream in(s);
  std::string line;
  for (int k = 1; std::getline(in, line); ++k) {
    if (k == n) return line;
  }
  return "";
}

TEST(GuardCustomShader, BoundsEveryLoopKind) {
  const std::string src =
      "#version 330 core\n"
      "out vec4 c;\n"
      "void main() {\n"
      "  float a = 0.0;\n"
      "  for (int i = 0; i < 10; ++i) a += 1.0;\n"
      "  for (;;) { a += 1.0; }\n"
      "  while (a > 0.0) a -= 1.0;\n"
      "  do { a += 1.0; } while (a < 3.0);\n"
      "  c = vec4(a);\n"
      "}\n";
  auto r = guard_custom_shader(src, 100);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const std::string& g = r.value();
  EXPECT_NE(g.find("for (int i = 0; ( i < 10) && dfm_loop_guard_step_();"), std::string::npos) << g;
  EXPECT_NE(g.find("for (; dfm_loop_guard_step_();)"), std::string::npos) << g;
  EXPECT_NE(g.find("while ((a > 0.0) && dfm_loop_guard_step_())"), std::string::npos) << g;
  EXPECT_NE(g.find("while ((a < 3.0) && dfm_loop_guard_step_())"), std::string::npos) << g;
  EXPECT_NE(g.find("<= 100;"), std::string::npos);
  // The declarations go after #version, and #line keeps line numbers for the compiler.
  EXPECT_EQ(line_n(g, 1), "#version 330 core");
  EXPECT_EQ(line_n(g, 4), "#line 2");
  EXPECT_EQ(line_n(g, 5), "out vec4 c;");
}

TEST(GuardCustomShader, LeavesNamesThatMerelyContainLoopWordsAlone) {
  const std::string src = "#version 330 core\nfloat format_(float forward) { return forward; }\n"
                          "// for (;;) in a comment\nvoid main() {}\n";
  auto r = guard_custom_shader(src);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r.value().find("dfm_loop_guard_step_()", r.value().find("#line")), std::string::npos);
}

TEST(GuardCustomShader, RefusesLoopsItCannotSee) {
  auto r = guard_custom_shader("#version 330 core\n#define LOOP for(;;)\nvoid main() { LOOP {} }\n");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("line 2"), std::string::npos) << r.status().message();
  EXPECT_FALSE(guard_custom_shader("#version 330 core\n#define F(a, b) a##b\nvoid main() {}\n").ok());
  EXPECT_FALSE(guard_custom_shader("#version 330 core\nvoid main() { /* open \n").ok());
  EXPECT_FALSE(guard_custom_shader("#version 330 core\nvoid main() { for (int i = 0 {} }\n").ok());
  EXPECT_FALSE(guard_custom_shader("#version 330 core\n").ok());
  EXPECT_FALSE(guard_custom_shader(std::string(kMaxCustomShaderBytes + 1, ' ')).ok());
}

TEST(ParseCompileLog, ReadsMesaNvidiaAndAmdFormats) {
  const auto d = parse_compile_log(
      "fragment shader: 0:12(5): error: `foo' undeclared\n"
      "0:14(1): warning: unused\n"
      "0(7) : error C1008: undefined variable \"bar\"\n"
      "ERROR: 0:9: 'baz' : undeclared identifier\n"
      "link: something else\n");
  ASSERT_EQ(d.size(), 5u);
  EXPECT_EQ(d[0].line, 12);
  EXPECT_EQ(d[0].column, 5);
  EXPECT_EQ(d[0].severity, "error");
  EXPECT_EQ(d[0].message, "`foo' undeclared");
  EXPECT_EQ(d[1].severity, "warning");
  EXPECT_EQ(d[1].line, 14);
  EXPECT_EQ(d[2].line, 7);
  EXPECT_EQ(d[2].message, "undefined variable \"bar\"");
  EXPECT_EQ(d[3].line, 9);
  EXPECT_EQ(d[3].severity, "error");
  EXPECT_EQ(d[4].line, 0);
  EXPECT_EQ(d[4].message, "link: something else");
}

}  // namespace
}  // namespace dfm::codegen
