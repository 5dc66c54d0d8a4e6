// The journal without a server process: the record frame (torn tails, bad checksums),
// the field encoding, and recovery + replay through SceneHost in a temporary directory
// (replay equals the original: scene, revision, undo history, also across a snapshot).
#include "rpc/journal.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "rpc/scene_host.h"
#include "scene/demo_scene.h"
#include "scene/image_asset.h"
#include "scene/serialization.h"

namespace dfm::rpc::journal {
namespace {

namespace fs = std::filesystem;

TEST(JournalFormat, Crc32IsTheZlibOne) {
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(crc32("", 0), 0u);
  // Chained over pieces equals one pass.
  EXPECT_EQ(crc32("6789", 4, crc32("12345", 5)), 0xCBF43926u);
}

std::string three_records() {
  return frame("first") + frame(std::string(1000, 'x')) + frame("third record");
}

TEST(JournalFormat, CleanFileReadsEveryRecord) {
  const std::string text = three_records();
  const Scan s = scan(text);
  EXPECT_TRUE(s.damage.empty()) << s.damage;
  ASSERT_EQ(s.bodies.size(), 3u);
  EXPECT_EQ(s.bodies[0], "first");
  EXPECT_EQ(s.bodies[1], std::string(1000, 'x'));
  EXPECT_EQ(s.bodies[2], "third record");
  EXPECT_EQ(s.good_bytes, text.size());
  EXPECT_TRUE(scan("").damage.empty());
}

TEST(JournalFormat, EveryTornTailIsDroppedAndTheRestKept) {
  const std::string text = three_records();
  const size_t two = frame("first").size() + frame(std::string(1000, 'x')).size();
  // Every cut inside the third record (header or body) keeps exactly the first two.
  for (size_t cut = two + 1; cut < text.size(); ++cut) {
    const Scan s = scan(std::string_view(text).substr(0, cut));
    ASSERT_FALSE(s.damage.empty()) << "cut at " << cut;
    ASSERT_EQ(s.bodies.size(), 2u) << "cut at " << cut;
    ASSERT_EQ(s.good_bytes, two) << "cut at " << cut;
  }
}

TEST(JournalFormat, BadChecksumStopsAtTheDamagedRecord) {
  const std::string text = three_records();
  const size_t first = frame("first").size();
  for (size_t at : {first + kFrameHeader, first + kFrameHeader + 500, first + 8 /* the crc */}) {
    std::string bad = text;
    bad[at] ^= 0x01;
    const Scan s = scan(bad);
    EXPECT_NE(s.damage.find("checksum"), std::string::npos) << s.damage;
    ASSERT_EQ(s.bodies.size(), 1u);
    EXPECT_EQ(s.good_bytes, first);
  }
  // A length over the file (a flipped length byte) is damage, never a read past the end.
  std::string bad = text;
  bad[first + 7] = char(0x7f);
  const Scan s = scan(bad);
  EXPECT_FALSE(s.damage.empty());
  EXPECT_EQ(s.bodies.size(), 1u);
  // Zeros where a record should start (a file extended but never written).
  const Scan z = scan(text + std::string(64, '\0'));
  EXPECT_NE(z.damage.find("marker"), std::string::npos) << z.damage;
  EXPECT_EQ(z.bodies.size(), 3u);
}

TEST(JournalFormat, FieldsRoundTrip) {
  scene::AddNodeRequest req;
  req.kind = scene::NodeKind::kBox;
  req.parent = 7;
  req.index = -1;
  req.name = "Crate";
  req.params = {{"size", {1.0f, 2.5f, -0.0f}}, {"color", {0.1f, 0.2f, 0.3f}}};  // -0 kept
  req.adopt = {9, 11};
  scene::Asset grid;
  grid.name = "Blob";
  auto g = std::make_shared<sdf::DistanceGrid>();
  g->size = {2, 3, 2};
  g->origin = {-1, 0, 0.5f};
  g->spacing = 0.25f;
  for (int i = 0; i < 12; ++i) g->values.push_back(float(i) * 0.1f - 0.3f);
  grid.grid = g;
  Writer w;
  w.add_request(req);
  w.asset(grid);
  w.u64(~uint64_t(0));
  const std::string text = w.take();

  Reader r(text);
  scene::AddNodeRequest back;
  scene::Asset asset;
  uint64_t big = 0;
  ASSERT_TRUE(r.add_request(&back));
  ASSERT_TRUE(r.asset(&asset));
  ASSERT_TRUE(r.u64(&big));
  EXPECT_TRUE(r.done());
  EXPECT_EQ(back.kind, req.kind);
  EXPECT_EQ(back.parent, 7u);
  EXPECT_EQ(back.index, -1);
  EXPECT_EQ(back.name, "Crate");
  ASSERT_EQ(back.params.size(), 2u);
  EXPECT_EQ(back.params[0].name, "size");
  EXPECT_EQ(back.params[0].value, req.params[0].value);
  EXPECT_TRUE(std::signbit(back.params[0].value[2]));
  EXPECT_EQ(back.adopt, req.adopt);
  ASSERT_TRUE(asset.grid);
  EXPECT_EQ(asset.name, "Blob");
  EXPECT_EQ(asset.grid->size, g->size);
  EXPECT_EQ(asset.grid->origin, g->origin);
  EXPECT_EQ(asset.grid->values, g->values);
  EXPECT_EQ(big, ~uint64_t(0));

  // Every truncation of the fields is refused, never read past the end.
  for (size_t cut = 0; cut < text.size() - 8; ++cut) {
    Reader t(std::string_view(text).substr(0, cut));
    scene::AddNodeRequest a;
    scene::Asset b;
    EXPECT_FALSE(t.add_request(&a) && t.asset(&b)) << "cut at " << cut;
  }
}

// A temporary state directory, removed afterwards.
struct TempDir {
  TempDir() {
    char tmpl[] = "/tmp/dfm-journal-test-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string path;
};

// One server's life over a state directory, without gRPC: recover, replay, serve edits.
struct Life {
  explicit Life(const std::string& dir, uint64_t compact_records = 1u << 20) {
    Options o;
    o.dir = dir;
    o.compact_records = compact_records;
    auto opened = StateDir::open(o, [this](const std::string& line) { log += line + "\n"; });
    EXPECT_TRUE(opened.ok()) << opened.status().message();
    state = std::move(opened.value());
    auto found = state->recover([] { return scene::make_demo_scene(); });
    EXPECT_TRUE(found.ok()) << found.status().message();
    host = std::make_unique<SceneHost>(std::move(found.value().base));
    replayed = replay(*host, found.value().records, [this](const std::string& l) { log += l + "\n"; });
    records = found.value().records.size();
    host->attach_journal(state.get());
    EXPECT_TRUE(state->start(found.value().next_sequence,
                             [this](Cut* c) { return host->cut_snapshot(c); })
                    .ok());
  }
  ~Life() {
    state->close();
    host.reset();
  }
  std::string log;
  std::unique_ptr<StateDir> state;
  std::unique_ptr<SceneHost> host;
  size_t replayed = 0, records = 0;
};

scene::NodeId add_sphere(SceneHost& host, float x) {
  scene::AddNodeRequest req;
  req.kind = scene::NodeKind::kSphere;
  auto r = host.add_node(req, {});
  EXPECT_TRUE(r.ok());
  EXPECT_TRUE(host.set_params(r.value().id, {{"radius", {x}}}, {}).ok());
  return r.value().id;
}

TEST(JournalRecovery, ReplayEqualsTheOriginalWithItsUndoHistory) {
  TempDir dir;
  std::string saved;
  uint64_t revision = 0;
  std::string undo_label;
  {
    Life a(dir.path);
    const scene::NodeId s1 = add_sphere(*a.host, 1);
    add_sphere(*a.host, 2);
    a.host->begin_group("Drag", {});
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(a.host->set_params(s1, {{"radius", {0.5f + i * 0.1f}}}, {}).ok());
    a.host->end_group({});
    ASSERT_TRUE(a.host->rename(s1, "Moon", {}).ok());
    ASSERT_TRUE(a.host->undo({}).ok());  // the rename
    ASSERT_TRUE(a.host->set_render_settings({{"max_steps", {100}}}, {}).ok());
    ASSERT_TRUE(a.host->undo({}).ok());
    ASSERT_TRUE(a.host->redo({}).ok());
    saved = a.host->save(&revision);
    undo_label = a.host->undo_label();
  }
  Life b(dir.path);
  EXPECT_EQ(b.replayed, b.records) << b.log;
  uint64_t back = 0;
  EXPECT_EQ(b.host->save(&back), saved);
  EXPECT_EQ(back, revision);
  EXPECT_EQ(b.host->undo_label(), undo_label);
  // The drag is one step, then the two adds.
  ASSERT_TRUE(b.host->undo({}).ok());  // settings
  auto drag = b.host->undo({});
  ASSERT_TRUE(drag.ok());
  EXPECT_EQ(drag.value().label, "Drag");
  EXPECT_TRUE(b.host->undo({}).ok());
}

TEST(JournalRecovery, AssetsMovesDeletesAndLoadsReplay) {
  TempDir dir;
  std::string saved;
  uint64_t revision = 0;
  {
    Life a(dir.path);
    scene::Asset grid;
    grid.name = "Blob";
    auto g = std::make_shared<sdf::DistanceGrid>();
    g->size = {3, 3, 3};
    g->spacing = 0.5f;
    for (int i = 0; i < 27; ++i) g->values.push_back(float(i % 5) * 0.25f - 0.5f);
    grid.grid = g;
    ASSERT_TRUE(a.host->add_grid(grid, {}, {}).ok());
    std::ifstream png(std::string(DFM_TEST_DATA_DIR) + "/golden/demo_320x240.png", std::ios::binary);
    std::stringstream bytes;
    bytes << png.rdbuf();
    auto image = scene::decode_image_asset(bytes.str(), "Demo");
    ASSERT_TRUE(image.ok()) << image.status().message();
    ASSERT_TRUE(a.host->add_image(image.value(), {}, {}).ok());
    const scene::NodeId s1 = add_sphere(*a.host, 1);
    const scene::NodeId s2 = add_sphere(*a.host, 2);
    scene::AddNodeRequest wrap;
    wrap.kind = scene::NodeKind::kRigidTransform;
    wrap.adopt = {s1};
    auto t = a.host->add_node(wrap, {});
    ASSERT_TRUE(t.ok());
    ASSERT_TRUE(a.host->move_node(s2, t.value().id, 0, {}).ok());
    ASSERT_TRUE(a.host->delete_node(s1, false, {}).ok());
    ASSERT_TRUE(a.host->load(scene::save_scene_json(scene::make_demo_scene()), {}).ok());
    ASSERT_TRUE(a.host->undo({}).ok());  // the load: back to the edited scene
    saved = a.host->save(&revision);
  }
  Life b(dir.path);
  EXPECT_EQ(b.replayed, b.records) << b.log;
  uint64_t back = 0;
  EXPECT_EQ(b.host->save(&back), saved);  // assets' data included (serialization.h)
  EXPECT_EQ(back, revision);
  EXPECT_EQ(b.host->snapshot()->assets().size(), 2u);
}

TEST(JournalRecovery, UndoPastASnapshotIsKeptAsItsState) {
  TempDir dir;
  std::string saved;
  uint64_t revision = 0;
  {
    Life a(dir.path);
    add_sphere(*a.host, 1);
    add_sphere(*a.host, 2);
    ASSERT_TRUE(a.state->compact_now());
    // These undo steps made before the snapshot: replay from it cannot rebuild them.
    ASSERT_TRUE(a.host->undo({}).ok());
    ASSERT_TRUE(a.host->undo({}).ok());
    add_sphere(*a.host, 3);
    saved = a.host->save(&revision);
  }
  {
    Life b(dir.path);
    EXPECT_EQ(b.replayed, b.records) << b.log;
    uint64_t back = 0;
    EXPECT_EQ(b.host->save(&back), saved);
    EXPECT_EQ(back, revision);
    // The step made after the snapshot is undoable after the restart.
    ASSERT_TRUE(b.host->undo({}).ok());
    saved = b.host->save(&revision);
  }
  Life c(dir.path);
  uint64_t back = 0;
  EXPECT_EQ(c.host->save(&back), saved);
  EXPECT_EQ(back, revision);
}

TEST(JournalRecovery, TornTailAndDamagedSnapshotAreDroppedWithALogLine) {
  TempDir dir;
  std::string saved_before_last;
  uint64_t revision_before_last = 0;
  {
    Life a(dir.path);
    add_sphere(*a.host, 1);
    ASSERT_TRUE(a.state->compact_now());
    add_sphere(*a.host, 2);
    ASSERT_TRUE(a.state->compact_now());
    const scene::NodeId s3 = add_sphere(*a.host, 3);
    saved_before_last = a.host->save(&revision_before_last);
    ASSERT_TRUE(a.host->rename(s3, "Last", {}).ok());  // its record is torn below
  }
  std::string newest_journal, newest_snapshot;
  for (const auto& e : fs::directory_iterator(dir.path)) {
    const std::string name = e.path().filename();
    if (name.rfind("journal-", 0) == 0 && name > newest_journal) newest_journal = name;
    if (name.rfind("snapshot-", 0) == 0 && name > newest_snapshot) newest_snapshot = name;
  }
  // A write cut short: the last record loses its last 3 bytes.
  const std::string jpath = dir.path + "/" + newest_journal;
  fs::resize_file(jpath, fs::file_size(jpath) - 3);
  // And a byte flipped in the middle of the newest snapshot.
  {
    const std::string spath = dir.path + "/" + newest_snapshot;
    std::fstream f(spath, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(long(fs::file_size(spath) / 2));
    f.put('#');
  }
  {
    Life b(dir.path);
    EXPECT_NE(b.log.find(newest_snapshot + " is damaged"), std::string::npos) << b.log;
    EXPECT_NE(b.log.find("falling back to the older snapshot"), std::string::npos) << b.log;
    EXPECT_NE(b.log.find(newest_journal + ": a record cut short"), std::string::npos) << b.log;
    EXPECT_EQ(b.replayed, b.records) << b.log;
    uint64_t back = 0;
    EXPECT_EQ(b.host->save(&back), saved_before_last);
    EXPECT_EQ(back, revision_before_last);
    // The journal goes on after the dropped record, and a restart finds a clean one.
    ASSERT_TRUE(b.host->set_render_settings({{"max_steps", {99}}}, {}).ok());
    saved_before_last = b.host->save(&revision_before_last);
  }
  Life c(dir.path);
  EXPECT_EQ(c.log.find("dropped"), std::string::npos) << c.log;
  uint64_t back = 0;
  EXPECT_EQ(c.host->save(&back), saved_before_last);
  EXPECT_EQ(back, revision_before_last);
}

}  // namespace
}  // namespace dfm::rpc::journal
