#include "rpc/journal.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include "rpc/scene_host.h"
#include "scene/image_asset.h"
#include "scene/serialization.h"

namespace dfm::rpc::journal {

using scene::Result;
using scene::Status;

namespace {

std::string errno_text() { return std::strerror(errno); }

bool write_all(int fd, std::string_view data) {
  while (!data.empty()) {
    const ssize_t n = ::write(fd, data.data(), data.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data.remove_prefix(size_t(n));
  }
  return true;
}

bool read_file(const std::string& path, std::string* out) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  out->clear();
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ::close(fd);
      return n == 0;
    }
    out->append(buf, size_t(n));
  }
}

void fsync_dir(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

bool make_dirs(const std::string& dir) {
  for (size_t at = 1; at <= dir.size(); ++at) {
    if (at == dir.size() || dir[at] == '/') {
      const std::string part = dir.substr(0, at);
      if (::mkdir(part.c_str(), 0700) != 0 && errno != EEXIST) return false;
    }
  }
  struct stat st {};
  return ::stat(dir.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

std::string numbered(const char* prefix, uint64_t n, const char* suffix) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s%020" PRIu64 "%s", prefix, n, suffix);
  return buf;
}

// "snapshot-00000000000000000042.dfm" -> 42
bool parse_numbered(const std::string& name, const std::string& prefix, const std::string& suffix,
                    uint64_t* n) {
  if (name.size() != prefix.size() + 20 + suffix.size() || name.rfind(prefix, 0) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
    return false;
  uint64_t v = 0;
  for (size_t i = prefix.size(); i < prefix.size() + 20; ++i) {
    if (name[i] < '0' || name[i] > '9') return false;
    v = v * 10 + uint64_t(name[i] - '0');
  }
  *n = v;
  return true;
}

constexpr uint32_t kSnapshotMagic = 0x534d4644;  // "DFMS"

std::string snapshot_body(const Cut& cut) {
  Writer w;
  w.u32(kSnapshotMagic);
  w.u64(cut.position);
  w.u64(cut.scene->revision());
  w.u64(cut.scene->topology_revision());
  w.bytes(scene::save_scene_json(*cut.scene));
  return w.take();
}

// A snapshot file read back: its position and scene, or why it cannot be used.
Result<Cut> read_snapshot(const std::string& path) {
  std::string text;
  if (!read_file(path, &text)) return Status::invalid("cannot read it: " + errno_text());
  const Scan s = scan(text);
  if (!s.damage.empty()) return Status::invalid(s.damage);
  if (s.bodies.size() != 1) return Status::invalid("it holds " + std::to_string(s.bodies.size()) + " records, not 1");
  Reader r(s.bodies[0]);
  uint32_t magic = 0;
  Cut cut;
  uint64_t revision = 0, topology = 0;
  std::string json;
  if (!r.u32(&magic) || magic != kSnapshotMagic || !r.u64(&cut.position) || !r.u64(&revision) ||
      !r.u64(&topology) || !r.bytes(&json) || !r.done())
    return Status::invalid("its record is not a snapshot");
  Result<scene::SceneGraph> parsed = scene::parse_scene_json(json);
  if (!parsed.ok()) return Status::invalid("its scene does not load: " + parsed.status().message());
  SceneHost::set_revisions(parsed.value(), revision, topology);
  cut.scene = std::make_shared<const scene::SceneGraph>(std::move(parsed.value()));
  return cut;
}

}  // namespace

StateDir::StateDir(Options options, Log log, int lock_fd)
    : options_(std::move(options)), log_(std::move(log)), lock_fd_(lock_fd) {}

StateDir::~StateDir() {
  close();
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

std::string StateDir::path(const std::string& name) const { return options_.dir + "/" + name; }

Result<std::unique_ptr<StateDir>> StateDir::open(Options options, Log log) {
  while (options.dir.size() > 1 && options.dir.back() == '/') options.dir.pop_back();
  if (options.dir.empty()) return Status::invalid("the state directory is empty");
  if (!make_dirs(options.dir))
    return Status::invalid("cannot create the state directory " + options.dir + ": " + errno_text());
  const std::string lock_path = options.dir + "/lock";
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (fd < 0) return Status::invalid("cannot open " + lock_path + ": " + errno_text());
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return Status::precondition("the state directory " + options.dir +
                                " is in use by another dfm-server");
  }
  return std::unique_ptr<StateDir>(new StateDir(std::move(options), std::move(log), fd));
}

Result<Recovered> StateDir::recover(const std::function<scene::SceneGraph()>& seed) {
  std::map<uint64_t, std::string> snapshots, segments;
  {
    DIR* d = ::opendir(options_.dir.c_str());
    if (!d) return Status::invalid("cannot read " + options_.dir + ": " + errno_text());
    while (dirent* e = ::readdir(d)) {
      const std::string name = e->d_name;
      uint64_t n = 0;
      if (parse_numbered(name, "snapshot-", ".dfm", &n)) snapshots[n] = name;
      else if (parse_numbered(name, "journal-", ".log", &n)) segments[n] = name;
      else if (name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0)
        std::remove(path(name).c_str());  // a snapshot that was never renamed into place
    }
    ::closedir(d);
  }
  Recovered out;
  if (snapshots.empty() && segments.empty()) {
    out.base = seed();
    out.fresh = true;
    Cut cut{std::make_shared<const scene::SceneGraph>(out.base), 0};
    if (!write_snapshot(cut)) return Status::invalid("cannot write the first snapshot in " + options_.dir);
    return out;
  }

  // Every snapshot that reads back whole.
  std::map<uint64_t, Cut> valid;
  for (const auto& [position, name] : snapshots) {
    Result<Cut> cut = read_snapshot(path(name));
    // A snapshot that cannot be used is renamed, so that later starts do not try it again.
    if (!cut.ok()) {
      log_("state: snapshot " + name + " is damaged (" + cut.status().message() +
           "); it is not used (kept as " + name + ".damaged)");
      std::rename(path(name).c_str(), (path(name) + ".damaged").c_str());
    } else if (cut.value().position != position) {
      log_("state: snapshot " + name + " says it is at record " +
           std::to_string(cut.value().position) + "; it is not used (kept as " + name + ".damaged)");
      std::rename(path(name).c_str(), (path(name) + ".damaged").c_str());
    } else {
      valid.emplace(position, std::move(cut.value()));
    }
  }

  // Every journal file's records, up to the first damaged one.
  struct Segment {
    std::string name;
    std::string text;
    std::vector<std::string_view> bodies;
  };
  std::map<uint64_t, Segment> read;
  for (const auto& [start, name] : segments) {
    Segment seg;
    seg.name = name;
    if (!read_file(path(name), &seg.text)) {
      log_("state: cannot read " + name + ": " + errno_text() + "; its records are dropped");
      continue;
    }
    Scan s = scan(seg.text);
    size_t good = s.good_bytes;
    std::string damage = s.damage;
    // A record whose sequence is not the next one is damage too (not ours, or misplaced).
    for (size_t i = 0; i < s.bodies.size(); ++i) {
      Reader r(s.bodies[i]);
      Head h;
      if (!read_head(r, &h) || h.sequence != start + i) {
        damage = "record " + std::to_string(start + i) + " has a bad head";
        s.bodies.resize(i);
        good = 0;
        for (std::string_view b : s.bodies) good += kFrameHeader + b.size();
        break;
      }
    }
    if (!damage.empty()) {
      log_("state: " + name + ": " + damage + " at byte " + std::to_string(good) +
           " (a write cut short by a crash, or a damaged file): its last " +
           std::to_string(seg.text.size() - good) + " bytes are dropped, its " +
           std::to_string(s.bodies.size()) + " records before them kept");
      if (::truncate(path(name).c_str(), off_t(good)) != 0)
        log_("state: cannot truncate " + name + ": " + errno_text());
    }
    seg.bodies = std::move(s.bodies);
    read.emplace(start, std::move(seg));
  }

  // How far the journal reaches from a position.
  auto reach = [&](uint64_t from) {
    uint64_t expect = from;
    for (const auto& [start, seg] : read) {
      const uint64_t end = start + seg.bodies.size();
      if (end <= expect) continue;
      if (start > expect) break;  // a gap
      expect = end;
    }
    return expect;
  };
  if (valid.empty()) {
    // Nothing to start from: keep the files aside and start from the seed.
    const std::string aside = options_.dir + "/unusable-" + std::to_string(long(std::time(nullptr)));
    make_dirs(aside);
    for (const auto& m : {snapshots, segments})
      for (const auto& [n, name] : m) std::rename(path(name).c_str(), (aside + "/" + name).c_str());
    log_("state: no snapshot in " + options_.dir + " is usable; its files were moved to " + aside +
         " and the server starts from its seed scene");
    out.base = seed();
    out.fresh = true;
    Cut cut{std::make_shared<const scene::SceneGraph>(out.base), 0};
    if (!write_snapshot(cut)) return Status::invalid("cannot write the first snapshot in " + options_.dir);
    return out;
  }
  // The base reaching farthest; of those the oldest (the most undo history is rebuilt).
  uint64_t base = valid.begin()->first, best = 0;
  for (const auto& [position, cut] : valid) {
    const uint64_t r = reach(position);
    if (r > best) {
      best = r;
      base = position;
    }
  }
  if (snapshots.rbegin()->first > base && !valid.count(snapshots.rbegin()->first))
    log_("state: falling back to the older snapshot " + snapshots.at(base) + " and the journal after it");
  for (const auto& [start, seg] : read) {
    if (start > best) {
      log_("state: " + seg.name + " starts at record " + std::to_string(start) +
           " after a gap at record " + std::to_string(best) + "; its " +
           std::to_string(seg.bodies.size()) + " records are dropped");
      std::rename(path(seg.name).c_str(), (path(seg.name) + ".dropped").c_str());
    }
  }
  for (const auto& [start, seg] : read) {
    for (size_t i = 0; i < seg.bodies.size(); ++i) {
      const uint64_t seq = start + i;
      if (seq >= base && seq < best) out.records.emplace_back(seg.bodies[i]);
    }
  }
  out.base = *valid.at(base).scene;
  out.next_sequence = best;
  for (const auto& [position, cut] : valid) snapshots_kept_[position] = snapshots.at(position);
  log_("state: restored from " + options_.dir + ": snapshot at record " + std::to_string(base) +
       " (revision " + std::to_string(out.base.revision()) + ") and " +
       std::to_string(out.records.size()) + " journal records");
  return out;
}

Status StateDir::start(uint64_t next_sequence, std::function<bool(Cut*)> cut_source) {
  std::lock_guard<std::mutex> lock(mutex_);
  next_sequence_ = next_sequence;
  const std::string name = numbered("journal-", next_sequence_, ".log");
  fd_ = ::open(path(name).c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0600);
  if (fd_ < 0) return Status::invalid("cannot create " + path(name) + ": " + errno_text());
  fsync_dir(options_.dir);
  cut_source_ = std::move(cut_source);
  compactor_ = std::thread([this] { compactor(); });
  return {};
}

uint64_t StateDir::append(Op op, uint64_t revision, std::string_view fields) {
  Writer w;
  std::lock_guard<std::mutex> lock(mutex_);
  w.u64(next_sequence_++);
  w.u8(uint8_t(op));
  w.u64(revision);
  std::string body = w.take();
  body.append(fields.data(), fields.size());
  pending_ += frame(body);
  pending_last_ = next_sequence_;  // the ticket: the sequence + 1
  ++since_cut_records_;
  since_cut_bytes_ += kFrameHeader + body.size();
  if (!compact_wanted_ && (since_cut_records_ >= options_.compact_records ||
                           since_cut_bytes_ >= options_.compact_bytes)) {
    compact_wanted_ = true;
    compact_cv_.notify_one();
  }
  return pending_last_;
}

void StateDir::flush_locked(std::unique_lock<std::mutex>& lock) {
  flushing_ = true;
  std::string batch;
  batch.swap(pending_);
  const uint64_t last = pending_last_;
  const int fd = fd_;
  lock.unlock();
  bool ok = true;
  std::string what;
  if (!batch.empty()) {
    ok = fd >= 0 && write_all(fd, batch) && ::fdatasync(fd) == 0;
    if (!ok) what = errno_text();
  }
  lock.lock();
  if (!ok && !failed_) {
    failed_ = true;
    log_("state: writing the journal failed (" + what + "); edits are no longer durable");
  }
  durable_ = std::max(durable_, last);
  flushing_ = false;
  durable_cv_.notify_all();
}

void StateDir::wait(uint64_t ticket) {
  std::unique_lock<std::mutex> lock(mutex_);
  while (durable_ < ticket) {
    if (!flushing_) flush_locked(lock);
    else durable_cv_.wait(lock);
  }
}

uint64_t StateDir::rotate_locked() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (flushing_) durable_cv_.wait(lock);
  if (!pending_.empty()) flush_locked(lock);
  if (fd_ >= 0) ::close(fd_);
  const std::string name = numbered("journal-", next_sequence_, ".log");
  fd_ = ::open(path(name).c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0600);
  if (fd_ < 0 && !failed_) {
    failed_ = true;
    log_("state: cannot create " + path(name) + " (" + errno_text() + "); edits are no longer durable");
  }
  fsync_dir(options_.dir);
  since_cut_records_ = 0;
  since_cut_bytes_ = 0;
  compact_wanted_ = false;
  return next_sequence_;
}

bool StateDir::write_snapshot(const Cut& cut) {
  const std::string name = numbered("snapshot-", cut.position, ".dfm");
  const std::string tmp = path(name) + ".tmp";
  const std::string data = frame(snapshot_body(cut));
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  bool ok = fd >= 0 && write_all(fd, data) && ::fsync(fd) == 0;
  const std::string what = errno_text();
  if (fd >= 0) ::close(fd);
  ok = ok && std::rename(tmp.c_str(), path(name).c_str()) == 0;
  if (!ok) {
    log_("state: cannot write " + path(name) + " (" + what + ")");
    std::remove(tmp.c_str());
    return false;
  }
  fsync_dir(options_.dir);
  std::lock_guard<std::mutex> lock(mutex_);
  snapshots_kept_[cut.position] = name;
  ++snapshots_;
  return true;
}

void StateDir::prune(uint64_t newest) {
  // Keep the newest two snapshots and the journal files from the older one on.
  std::map<uint64_t, std::string> drop_snapshots;
  uint64_t keep_from = newest;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    while (snapshots_kept_.size() > 2) {
      drop_snapshots.insert(*snapshots_kept_.begin());
      snapshots_kept_.erase(snapshots_kept_.begin());
    }
    keep_from = snapshots_kept_.begin()->first;
  }
  for (const auto& [position, name] : drop_snapshots) std::remove(path(name).c_str());
  std::map<uint64_t, std::string> segments;
  std::vector<std::string> stale;
  if (DIR* d = ::opendir(options_.dir.c_str())) {
    while (dirent* e = ::readdir(d)) {
      const std::string name = e->d_name;
      uint64_t n = 0;
      if (parse_numbered(name, "journal-", ".log", &n)) segments[n] = name;
      else if (parse_numbered(name, "snapshot-", ".dfm", &n) && n < keep_from) stale.push_back(name);
    }
    ::closedir(d);
  }
  for (const std::string& name : stale) std::remove(path(name).c_str());
  // A file's records end where the next file starts.
  for (auto it = segments.begin(); it != segments.end(); ++it) {
    const auto next = std::next(it);
    if (next != segments.end() && next->first <= keep_from) std::remove(path(it->second).c_str());
  }
}

bool StateDir::compact_now() {
  Cut cut;
  if (!cut_source_ || !cut_source_(&cut)) return false;
  if (!write_snapshot(cut)) return false;
  prune(cut.position);
  return true;
}

void StateDir::compactor() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stopping_) {
    if (!compact_wanted_) {
      compact_cv_.wait(lock);
      continue;
    }
    lock.unlock();
    const bool cut_made = compact_now();
    lock.lock();
    // No cut while a group is open: try again a little later.
    if (!cut_made && !stopping_) compact_cv_.wait_for(lock, std::chrono::milliseconds(200));
  }
}

void StateDir::close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    compact_cv_.notify_all();
  }
  if (compactor_.joinable()) compactor_.join();
  std::unique_lock<std::mutex> lock(mutex_);
  while (flushing_) durable_cv_.wait(lock);
  if (!pending_.empty()) flush_locked(lock);
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

uint64_t StateDir::records_written() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return durable_;
}

uint64_t StateDir::snapshots_written() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return snapshots_;
}

std::string default_state_dir(const std::string& listen) {
  std::string root;
  const char* xdg = std::getenv("XDG_STATE_HOME");
  const char* home = std::getenv("HOME");
  if (xdg && xdg[0] == '/') root = xdg;
  else if (home && home[0]) root = std::string(home) + "/.local/state";
  else return {};
  std::string name = listen;
  for (char& c : name) {
    const bool keep = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                      c == '.' || c == '-';
    if (!keep) c = '_';
  }
  return root + "/dfm/" + name;
}

}  // namespace dfm::rpc::journal
