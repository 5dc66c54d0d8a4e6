// .df files (mesh/df_file.h): the byte layout documented in the header, round trips,
// refused headers, and sampling the scene for export.
#include "mesh/df_file.h"

#include <atomic>
#include <cmath>
#include <cstring>
#include <string>

#include <gtest/gtest.h>

#include "mesh_test_util.h"

namespace dfm::mesh {
namespace {

sdf::DistanceGrid small_grid() {
  sdf::DistanceGrid g;
  g.size = {3, 4, 5};
  g.spacing = 0.25f;
  g.origin = -0.5f * glm::vec3(g.size - 1) * g.spacing;
  for (int i = 0; i < 60; ++i) g.values.push_back(float(i) * 0.125f - 3.0f + 1.0f / 3.0f);
  return g;
}

int32_t le_i32(const std::string& b, size_t at) {
  const auto* u = reinterpret_cast<const unsigned char*>(b.data() + at);
  return int32_t(uint32_t(u[0]) | uint32_t(u[1]) << 8 | uint32_t(u[2]) << 16 | uint32_t(u[3]) << 24);
}

float le_f32(const std::string& b, size_t at) {
  const uint32_t u = uint32_t(le_i32(b, at));
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

std::string header(int32_t nx, int32_t ny, int32_t nz, int32_t n) {
  std::string h;
  for (int32_t v : {nx, ny, nz, n})
    for (int k = 0; k < 4; ++k) h.push_back(char((uint32_t(v) >> (8 * k)) & 0xff));
  return h;
}

TEST(DfFile, ByteLayoutIsTheDocumentedOne) {
  const sdf::DistanceGrid g = small_grid();
  const Result<std::string> bytes = write_df(g);
  ASSERT_TRUE(bytes.ok()) << bytes.status().message();
  const std::string& b = bytes.value();
  ASSERT_EQ(b.size(), 16u + 4u * 60u);
  EXPECT_EQ(le_i32(b, 0), 3);
  EXPECT_EQ(le_i32(b, 4), 4);
  EXPECT_EQ(le_i32(b, 8), 5);
  EXPECT_EQ(le_i32(b, 12), 4);  // 1 / 0.25 samples per unit
  for (int z = 0; z < 5; ++z)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 3; ++x) {
        EXPECT_EQ(le_f32(b, 16 + 4 * size_t(x + 3 * (y + 4 * z))), g.at(x, y, z));
      }
}

TEST(DfFile, RoundTrip) {
  const sdf::DistanceGrid g = small_grid();
  const Result<sdf::DistanceGrid> back = read_df(write_df(g).value());
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back.value().size, g.size);
  EXPECT_EQ(back.value().spacing, g.spacing);
  EXPECT_EQ(back.value().values, g.values);
  // No origin in the format: centred on the world origin.
  EXPECT_EQ(back.value().origin, glm::vec3(-0.25f, -0.375f, -0.5f));
}

void expect_refused(const std::string& bytes, const std::string& needle) {
  const Result<sdf::DistanceGrid> r = read_df(bytes);
  ASSERT_FALSE(r.ok()) << "accepted; expected '" << needle << "'";
  EXPECT_EQ(r.status().message().rfind("df: ", 0), 0u) << r.status().message();
  EXPECT_NE(r.status().message().find(needle), std::string::npos) << r.status().message();
}

TEST(DfFile, BadHeadersAreRefused) {
  const std::string data(4 * 8, '\0');
  expect_refused("", "shorter than the 16-byte header");
  expect_refused(header(2, 2, 2, 1).substr(0, 10), "shorter than the 16-byte header");
  expect_refused(header(1, 2, 2, 1) + data, "samples along x must be in [2, 1024], the header says 1");
  expect_refused(header(2, 2000, 2, 1) + data, "along y");
  expect_refused(header(2, 2, -5, 1) + data, "along z");
  expect_refused(header(2, 2, 2, 0) + data, "samples per unit");
  expect_refused(header(2, 2, 2, 1) + data.substr(4), "(truncated)");
  expect_refused(header(2, 2, 2, 1) + data + "x", "(trailing data)");
  // A header that would need gigabytes, with none of them there.
  expect_refused(header(1024, 1024, 1024, 1) + data, "truncated");
  std::string nan_value = header(2, 2, 2, 1) + data;
  const float nan = std::nanf("");
  std::memcpy(&nan_value[16 + 4 * 5], &nan, 4);
  expect_refused(nan_value, "sample (1, 0, 1) is not a finite number");
  EXPECT_TRUE(read_df(header(2, 2, 2, 1) + data).ok());
}

TEST(DfFile, WriteRefusesWhatTheFormatCannotHold) {
  sdf::DistanceGrid g = small_grid();
  g.spacing = 0.3f;  // 3.33 samples per unit
  EXPECT_NE(write_df(g).status().message().find("whole number"), std::string::npos);
  g.spacing = 3.0f;  // would round to 0 samples per unit
  EXPECT_FALSE(write_df(g).ok());
  g = small_grid();
  g.values[7] = INFINITY;
  EXPECT_NE(write_df(g).status().message().find("sample 7"), std::string::npos);
  g = small_grid();
  g.values.pop_back();
  EXPECT_FALSE(write_df(g).ok());
}

TEST(DfFile, SampleTheSceneAndReadItBack) {
  const sdf::Program sphere = test_util::sphere_program(1.0f);
  const Result<sdf::DistanceGrid> g = sample_program_grid(sphere, glm::vec3(-1.5f), glm::vec3(1.5f), 8);
  ASSERT_TRUE(g.ok()) << g.status().message();
  EXPECT_EQ(g.value().size, glm::ivec3(25));
  EXPECT_EQ(g.value().spacing, 0.125f);
  EXPECT_FLOAT_EQ(g.value().at(12, 12, 12), -1.0f);
  EXPECT_FLOAT_EQ(g.value().at(0, 12, 12), 0.5f);
  const Result<sdf::DistanceGrid> back = read_df(write_df(g.value()).value());
  ASSERT_TRUE(back.ok());
  // The box was centred on the origin, so the read-back grid lands where it was.
  // Trilinear interpolation errs by at most h^2 / 8 times the sum of the field's second
  // derivatives, 2 / |p| for |p| - 1: h^2 / (4 |p|).
  EXPECT_EQ(back.value().box_min(), glm::vec3(-1.5f));
  for (const glm::vec3& p : test_util::random_points(1000, glm::vec3(-1.5f), glm::vec3(1.5f), 3)) {
    if (glm::length(p) < 0.3f) continue;
    EXPECT_NEAR(sdf::sample_grid(back.value(), p), glm::length(p) - 1.0f,
                0.125f * 0.125f / (4.0f * glm::length(p)) + 1e-5f);
  }
}

TEST(DfFile, SampleRefusesBadRequests) {
  const sdf::Program sphere = test_util::sphere_program();
  EXPECT_FALSE(sample_program_grid(sphere, glm::vec3(1.0f), glm::vec3(-1.0f), 8).ok());
  EXPECT_FALSE(sample_program_grid(sphere, glm::vec3(-1.0f), glm::vec3(1.0f), 0).ok());
  EXPECT_NE(sample_program_grid(sphere, glm::vec3(-100.0f), glm::vec3(100.0f), 8).status().message().find("1024"),
            std::string::npos);
  std::atomic<bool> cancel{true};
  const auto c = sample_program_grid(sphere, glm::vec3(-1.0f), glm::vec3(1.0f), 8, nullptr, &cancel);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().message(), "export cancelled");
}

}  // namespace
}  // namespace dfm::mesh
