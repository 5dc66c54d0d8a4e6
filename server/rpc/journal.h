// The server's durable state (dfm-server --state-dir DIR): an append-only journal of the
// edits SceneHost accepted, compacted now and then into snapshots, and the recovery that
// rebuilds the scene, its assets, its revision and its undo history from them on start.
//
// What is journaled: the edit, not the state it produced. Each accepted edit is written
// as the request SceneHost validated (an add with its parameters, a set_params with its
// values, an import with its grid samples or image file, a load with the file, undo,
// redo, group begin and end) plus the revision it produced; recovery replays the records
// through the same public SceneHost methods, so replay runs the very code the original
// edit ran: ids, names, counters, revisions and undo steps come out the same, and the
// record of a one-parameter edit of a 100,000-node scene is a few dozen bytes, not the
// scene. Replay checks each record's revision against the one it produced; a mismatch is
// logged (it would mean replay diverged).
//
// Undo and redo are journaled as operations too, which is only sound when the step they
// take back exists in the replayed history. Replay starts at a snapshot, with an empty
// history, so the step of an edit made before that snapshot is not there: SceneHost
// tracks which of its steps replay can rebuild (those made since the newest snapshot)
// and journals an undo or redo of any other step as its resulting scene instead (a
// kState record; replay then sets that scene and starts its history afresh, as the live
// server's own would look to a later restart). The undo history is therefore restored
// for the edits since the snapshot recovery starts from: recovery starts from the oldest
// snapshot it keeps (two are kept) whose journal reaches the end, so at least the last
// `compact_records` edits stay undoable over a restart.
//
// Files in DIR:
//   snapshot-<P>.dfm   the scene after the first P records (one framed record: P, the
//                      revision counters and the scene file, serialization.h)
//   journal-<S>.log    framed records S, S+1, ... appended in order
//   lock               flock'd by the server that owns DIR (a second one is refused)
// A record is framed as: "DFMR", u32 length of the body, u32 CRC-32 of the body, body; all
// little-endian. A body is u64 sequence, u8 op, u64 revision produced, then the op's fields.
// A torn tail (a killed write: short header, short body, bad checksum) is detected by the
// frame and cut off with a log line, never replayed; a damaged snapshot is skipped for an
// older one plus the journal from there, also with a log line.
//
// Durability: an edit's record is appended to an in-memory batch while SceneHost holds
// its lock (so records are in the order of edits) and the edit waits, after the lock is
// released, until a write + fdatasync covering it returns (group commit: whoever waits
// first writes the batch of everyone waiting). Only then is the edit acknowledged and
// announced to other clients. Compaction runs on the journal's own thread: at a cut taken
// under SceneHost's lock it starts a new journal file, writes the snapshot to a temporary
// file, fsyncs it, renames it into place, fsyncs DIR, and then deletes what no kept
// snapshot needs.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "scene/graph.h"
#include "scene/status.h"

namespace dfm::rpc {

class SceneHost;

namespace journal {

// CRC-32 (IEEE 802.3, the zlib one), chained through `crc`.
uint32_t crc32(const void* data, size_t size, uint32_t crc = 0);

enum class Op : uint8_t {
  kAddNode = 1,
  kAddGrid = 2,
  kAddImage = 3,
  kDelete = 4,
  kSetParams = 5,
  kRename = 6,
  kMove = 7,
  kRenderSettings = 8,
  kUndo = 9,
  kRedo = 10,
  kBeginGroup = 11,
  kEndGroup = 12,
  kLoad = 13,
  kState = 14,  // the scene after an undo / redo replay cannot rebuild (above)
};
const char* op_name(Op op);

// Little-endian field writer and bounds-checked reader for record bodies.
class Writer {
 public:
  void u8(uint8_t v) { out_.push_back(char(v)); }
  void u32(uint32_t v);
  void u64(uint64_t v);
  void i32(int32_t v) { u32(uint32_t(v)); }
  void f32(float v);
  void bytes(std::string_view s);  // u64 length + bytes
  void floats(const std::vector<float>& v);
  void params(const scene::ParamList& p);
  void add_request(const scene::AddNodeRequest& r);
  void asset(const scene::Asset& a);  // a grid's samples or an image's file, name, kind
  std::string take() { return std::move(out_); }
  const std::string& str() const { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  explicit Reader(std::string_view in) : in_(in) {}
  bool u8(uint8_t* v);
  bool u32(uint32_t* v);
  bool u64(uint64_t* v);
  bool i32(int32_t* v);
  bool f32(float* v);
  bool bytes(std::string* s);
  bool floats(std::vector<float>* v);
  bool params(scene::ParamList* p);
  bool add_request(scene::AddNodeRequest* r);
  bool asset(scene::Asset* a);  // an image is decoded again (image_asset.h)
  bool done() const { return at_ == in_.size(); }

 private:
  std::string_view in_;
  size_t at_ = 0;
};

// -- the record frame (pure: the unit test's subject) --
constexpr uint32_t kFrameMagic = 0x524d4644;  // "DFMR"
constexpr size_t kFrameHeader = 12;
constexpr size_t kMaxRecordBody = size_t(1) << 31;

std::string frame(std::string_view body);

struct Scan {
  std::vector<std::string_view> bodies;  // views into the scanned text
  size_t good_bytes = 0;                 // the records before any damage end here
  std::string damage;                    // empty: clean to the end; else what was wrong
};
// Reads framed records from the start of `text` up to the end or the first damaged one
// (short header, bad magic, length over kMaxRecordBody or past the end, bad checksum).
Scan scan(std::string_view text);

// A record body's common head.
struct Head {
  uint64_t sequence = 0;
  Op op = Op::kAddNode;
  uint64_t revision = 0;
};
bool read_head(Reader& r, Head* head);

// -- the state directory --
struct Options {
  std::string dir;
  // A snapshot is cut after this many records or bytes of journal since the last one.
  uint64_t compact_records = 4096;
  uint64_t compact_bytes = uint64_t(256) << 20;
};

// What recovery found: the scene to start from and the records to replay on it.
struct Recovered {
  scene::SceneGraph base;
  std::vector<std::string> records;  // bodies, in sequence order
  uint64_t next_sequence = 0;        // the sequence the next record gets
  bool fresh = false;                // DIR held no state: `base` is the seed
};

// A scene cut for a snapshot (SceneHost::cut_snapshot).
struct Cut {
  std::shared_ptr<const scene::SceneGraph> scene;
  uint64_t position = 0;  // records before it
};

class StateDir {
 public:
  using Log = std::function<void(const std::string&)>;
  ~StateDir();
  StateDir(const StateDir&) = delete;
  StateDir& operator=(const StateDir&) = delete;

  // Creates DIR if needed and takes its lock (an error names the other owner's DIR).
  static scene::Result<std::unique_ptr<StateDir>> open(Options options, Log log);
  // Reads DIR: the newest usable state, or (none there) `seed()` made durable as the
  // first snapshot. Says on the log what it found and what it dropped.
  scene::Result<Recovered> recover(const std::function<scene::SceneGraph()>& seed);

  // Appending (after recovery and replay; `next_sequence` from recover()).
  scene::Status start(uint64_t next_sequence,
                      std::function<bool(Cut*)> cut_source);
  // Called with SceneHost's lock held: adds the record to the batch; returns its ticket.
  uint64_t append(Op op, uint64_t revision, std::string_view fields);
  // Returns once the record of `ticket` is on disk (fdatasync'd).
  void wait(uint64_t ticket);
  // Called with SceneHost's lock held at a cut: the next record starts a new file.
  // Returns the cut's position (the records before it).
  uint64_t rotate_locked();
  // Cuts and writes a snapshot now, on the caller's thread (what the compaction thread
  // does when the journal has grown; tests). False when no cut could be made (a group is
  // open) or the snapshot could not be written.
  bool compact_now();
  // Writes what is pending and stops the compaction thread (SIGTERM).
  void close();

  // Counters (bench, tests): the sequence durable records reach, snapshots written.
  uint64_t records_written() const;
  uint64_t snapshots_written() const;

 private:
  StateDir(Options options, Log log, int lock_fd);
  void flush_locked(std::unique_lock<std::mutex>& lock);  // leader of a group commit
  void compactor();
  bool write_snapshot(const Cut& cut);
  void prune(uint64_t keep_from);
  std::string path(const std::string& name) const;

  Options options_;
  Log log_;
  int lock_fd_ = -1;

  mutable std::mutex mutex_;
  std::condition_variable durable_cv_;
  std::condition_variable compact_cv_;
  int fd_ = -1;                  // the journal file appended to
  std::string pending_;          // framed records not yet written
  uint64_t next_sequence_ = 0;
  uint64_t pending_last_ = 0;    // ticket of the newest record in pending_ (0: none)
  uint64_t durable_ = 0;         // every ticket <= this is on disk
  bool flushing_ = false;
  bool failed_ = false;          // a write failed: logged once, then best effort
  uint64_t since_cut_records_ = 0;
  uint64_t since_cut_bytes_ = 0;
  bool compact_wanted_ = false;
  bool stopping_ = false;
  uint64_t snapshots_ = 0;
  std::map<uint64_t, std::string> snapshots_kept_;  // position -> file name
  std::function<bool(Cut*)> cut_source_;
  std::thread compactor_;
};

// Replays recovered records on `host` (before it serves), logging what does not replay
// as recorded. Returns the number of records replayed as recorded.
size_t replay(SceneHost& host, const std::vector<std::string>& records, const StateDir::Log& log);

// The directory a server keeps its state in when no --state-dir is given:
// $XDG_STATE_HOME (else ~/.local/state) / dfm / <listen address, [^A-Za-z0-9.-] as '_'>.
// Empty when neither XDG_STATE_HOME nor HOME is set.
std::string default_state_dir(const std::string& listen);

}  // namespace journal
}  // namespace dfm::rpc
