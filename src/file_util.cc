#include "file_util.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <system_error>

#include "phongfit/core/error.h"

namespace phongfit {
namespace fs = std::filesystem;

namespace {

// The temporaries being written, for the signal handler: a fixed table of pointers to their
// names, as a handler may neither allocate nor lock. An output that finds the table full is still
// never renamed into place if interrupted; only its temporary would stay.
std::array<std::atomic<const char*>, 16> live_temporaries{};

void RegisterTemporary(const char* name) {
  for (auto& slot : live_temporaries) {
    const char* expected = nullptr;
    if (slot.compare_exchange_strong(expected, name)) return;
  }
}

void UnregisterTemporary(const char* name) {
  for (auto& slot : live_temporaries) {
    const char* expected = name;
    if (slot.compare_exchange_strong(expected, nullptr)) return;
  }
}

// Creates a new, empty temporary beside `target` (so that the final rename stays on one file
// system and is atomic) under a name no other process can predict or share: the process id and 64
// random bits, opened with O_EXCL (so a file or link planted under that name is never written
// through). Mode 0666 less the umask, as the output itself would get (mkstemp's 0600 would make
// every output private). The name is registered for the signal handler before the file exists, so
// no signal finds a temporary it does not know. Returns the open descriptor; throws InputError
// with errno's message.
int CreateTemporary(const fs::path& target, fs::path* temporary) {
  std::random_device entropy;
  for (int attempt = 0; attempt < 100; ++attempt) {
    char suffix[40];
    std::snprintf(suffix, sizeof suffix, ".tmp.%ld.%08x%08x", static_cast<long>(::getpid()),
                  entropy(), entropy());
    *temporary = target;
    *temporary += suffix;
    RegisterTemporary(temporary->c_str());
    const int fd = ::open(temporary->c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) return fd;
    const int error = errno;
    UnregisterTemporary(temporary->c_str());
    if (error != EEXIST) {
      throw InputError(target.string() + ": cannot open for writing: " + std::strerror(error));
    }
  }
  throw InputError(target.string() + ": cannot create a temporary file beside it");
}

// Makes the directory entry of a rename durable (the data are already: Commit syncs the file).
void SyncDirectory(const fs::path& target) {
  const fs::path parent = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  const int fd = ::open(parent.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;  // a directory we may not open: the rename stands, only its durability waits
  ::fsync(fd);
  ::close(fd);
}

// Every output is created through here: the one place where an output is held against the inputs.
void CheckOutputPath(const fs::path& path) {
  if (path.empty()) {
    throw InputError("the output file name is empty: give a file name, or - for standard output");
  }
  CheckNotAnInput(path);
}

extern "C" void RemoveTemporariesAndDie(int signal_number) {
  for (auto& slot : live_temporaries) {
    if (const char* name = slot.exchange(nullptr)) ::unlink(name);  // async-signal-safe
  }
  std::signal(signal_number, SIG_DFL);
  std::raise(signal_number);
}

}  // namespace

void RemoveTemporariesOnSignal() {
  // Every signal whose default action ends the process and that a run may meet: interrupts and
  // kills (INT, TERM, HUP, QUIT), a closed pipe downstream (PIPE), the file size limit (XFSZ) and
  // a timeout's alarm (ALRM).
  for (const int signal_number : {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGPIPE, SIGXFSZ, SIGALRM}) {
    // A signal ignored from the start (nohup, a background job) stays ignored.
    if (std::signal(signal_number, RemoveTemporariesAndDie) == SIG_IGN) {
      std::signal(signal_number, SIG_IGN);
    }
  }
}

namespace {

// Writes `write` to `stream` opened on `path`; throws InputError naming `name` and errno's reason.
void WriteStream(const fs::path& path, const std::string& name,
                 const std::function<void(std::ostream&)>& write) {
  std::ofstream stream(path, std::ios::binary | std::ios::trunc);
  if (!stream) throw InputError(name + ": cannot open for writing: " + std::strerror(errno));
  errno = 0;
  write(stream);
  stream.flush();
  if (!stream) {
    throw InputError(name + ": write failed" +
                     (errno != 0 ? std::string(": ") + std::strerror(errno) : std::string()));
  }
}

}  // namespace

void WriteFileAtomically(const fs::path& path, const std::function<void(std::ostream&)>& write) {
  CheckOutputPath(path);
  if (path == "-") {
    write(std::cout);
    std::cout.flush();
    if (!std::cout) throw InputError("cannot write to standard output");
    return;
  }
  std::error_code ec;
  if (fs::exists(path, ec) && !fs::is_regular_file(path, ec) && !fs::is_directory(path, ec)) {
    // A device or pipe (/dev/null, /dev/stdout, a FIFO): renaming a temporary onto it would
    // replace the device by a regular file, so write to it directly.
    WriteStream(path, path.string(), write);
    return;
  }
  AtomicOutputPath out(path);
  WriteStream(out.temporary(), path.string(), write);
  out.Commit();
}

AtomicOutputPath::AtomicOutputPath(fs::path target) : target_(std::move(target)) {
  CheckOutputPath(target_);
  std::error_code ec;
  if (fs::is_directory(target_, ec)) {
    throw InputError(target_.string() + ": is a directory; expected a file name to write");
  }
  if (fs::exists(target_, ec) && !fs::is_regular_file(target_, ec)) {
    // Renaming onto a device would replace it (/dev/null!): refuse up front.
    throw InputError(target_.string() + ": not a regular file");
  }
  const fs::path parent = target_.parent_path();
  if (!parent.empty() && !fs::is_directory(parent)) {
    throw InputError(target_.string() + ": directory " + parent.string() + " does not exist");
  }
  fd_ = CreateTemporary(target_, &temporary_);
}

AtomicOutputPath::~AtomicOutputPath() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_) {
    std::error_code ignored;
    fs::remove(temporary_, ignored);
  }
  UnregisterTemporary(temporary_.c_str());  // after the removal: a signal meanwhile unlinks it
}

void AtomicOutputPath::Commit() {
  // The data reach the disk before the name does: after a power cut the target is the old file or
  // the whole new one, never a truncated one. The writers (ofstream, OpenEXR, OpenCV) reopen the
  // temporary by name and truncate it in place, so this descriptor still refers to their file.
  if (::fsync(fd_) != 0) {
    throw InputError(target_.string() + ": write failed: " + std::strerror(errno));
  }
  ::close(fd_);
  fd_ = -1;
  std::error_code ec;
  fs::rename(temporary_, target_, ec);
  if (ec) throw InputError(target_.string() + ": cannot rename into place: " + ec.message());
  committed_ = true;
  SyncDirectory(target_);
}

namespace {

[[noreturn]] void FailSameFile(const fs::path& path, const std::string& role,
                               const fs::path& earlier, const std::string& earlier_role) {
  throw InputError(path.string() + ": the " + role + " would replace the " + earlier_role +
                   ", written to " + earlier.string() +
                   " by this run: give the outputs different names");
}

// Whether `write` writes what the file `path` holds.
bool WritesWhatIsIn(const fs::path& path, const std::function<void(std::ostream&)>& write) {
  std::ostringstream text;
  write(text);
  std::ifstream in(path, std::ios::binary);
  std::ostringstream held;
  held << in.rdbuf();
  return in && text.str() == held.str();
}

}  // namespace

void OutputSet::Add(const fs::path& path, const std::function<void(std::ostream&)>& write,
                    const std::string& role) {
  CheckOutputPath(path);
  if (path == "-") {
    std::ostringstream text;
    write(text);
    standard_output_ += text.str();
    return;
  }
  std::error_code ec;
  if (fs::exists(path, ec) && !fs::is_regular_file(path, ec) && !fs::is_directory(path, ec)) {
    devices_.emplace_back(path, write);  // written at Commit (see WriteFileAtomically)
    return;
  }
  if (const Claimed* earlier = FindClaimed(path)) {
    if (!earlier->temporary.empty() && WritesWhatIsIn(earlier->temporary, write)) return;
    FailSameFile(path, role, earlier->path, earlier->role);
  }
  auto out = std::make_unique<AtomicOutputPath>(path);
  WriteStream(out->temporary(), path.string(), write);
  claimed_.push_back({path, role, out->temporary()});
  files_.push_back(std::move(out));
}

AtomicOutputPath& OutputSet::AddPath(const fs::path& path, const std::string& role) {
  auto out = std::make_unique<AtomicOutputPath>(path);  // held against the inputs first
  if (const Claimed* earlier = FindClaimed(path)) {
    FailSameFile(path, role, earlier->path, earlier->role);
  }
  claimed_.push_back({path, role, {}});
  files_.push_back(std::move(out));
  return *files_.back();
}

void OutputSet::Commit() {
  // Every temporary is complete before the first rename; the renames themselves fail only where
  // the directory changes under the run.
  for (auto& [path, write] : devices_) WriteStream(path, path.string(), write);
  for (auto& file : files_) file->Commit();
  files_.clear();
  devices_.clear();
  if (!standard_output_.empty()) {
    std::cout << standard_output_;
    std::cout.flush();
    standard_output_.clear();
    if (!std::cout) throw InputError("cannot write to standard output");
  }
}

std::string ReadTextFile(const fs::path& path) {
  NoteInput(path);
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError(path.string() + ": is a directory, not a file");
  std::ifstream stream(path, std::ios::binary);
  if (!stream) {
    throw InputError(path.string() + ": cannot open for reading: " + std::strerror(errno));
  }
  std::ostringstream text;
  text << stream.rdbuf();
  if (stream.bad()) throw InputError(path.string() + ": read failed");
  return text.str();
}

namespace {

struct NotedInput {
  fs::path name;       // as the run named it, for the message
  fs::path canonical;  // absolute, normalised, symbolic links resolved
  bool exists = false;
  dev_t device = 0;
  ino_t inode = 0;
};

struct InputRegistry {
  std::mutex mutex;
  bool enabled = false;
  std::vector<NotedInput> inputs;
  std::set<fs::path> canonical;  // of `inputs`: a file read again (a batch's shared mask) once
};

InputRegistry& Inputs() {
  static InputRegistry registry;
  return registry;
}

// Identity and normalised name of `path` (stat follows symbolic links, as opening does).
NotedInput Identify(const fs::path& path) {
  NotedInput noted;
  noted.name = path;
  std::error_code ec;
  noted.canonical = fs::weakly_canonical(fs::absolute(path, ec), ec);
  if (ec) noted.canonical = fs::absolute(path, ec).lexically_normal();
  struct stat info;
  if (::stat(path.c_str(), &info) == 0) {
    noted.exists = true;
    noted.device = info.st_dev;
    noted.inode = info.st_ino;
  }
  return noted;
}

// Whether `a` and `b` name one file: the same identity where both exist, else the same
// normalised name.
bool SameFile(const NotedInput& a, const NotedInput& b) {
  const bool same_identity = a.exists && b.exists && a.device == b.device && a.inode == b.inode;
  return same_identity || a.canonical == b.canonical;
}

}  // namespace

const OutputSet::Claimed* OutputSet::FindClaimed(const fs::path& path) const {
  const NotedInput output = Identify(path);
  for (const Claimed& earlier : claimed_) {
    if (SameFile(output, Identify(earlier.path))) return &earlier;
  }
  return nullptr;
}

void GuardInputs() {
  InputRegistry& registry = Inputs();
  std::lock_guard<std::mutex> lock(registry.mutex);
  registry.enabled = true;
}

void NoteInput(const fs::path& input) {
  InputRegistry& registry = Inputs();
  {
    std::lock_guard<std::mutex> lock(registry.mutex);
    if (!registry.enabled) return;
  }
  NotedInput noted = Identify(input);
  std::lock_guard<std::mutex> lock(registry.mutex);
  if (registry.canonical.insert(noted.canonical).second) {
    registry.inputs.push_back(std::move(noted));
  }
}

void CheckNotAnInput(const fs::path& output) {
  if (output == "-") return;
  InputRegistry& registry = Inputs();
  std::vector<NotedInput> inputs;
  {
    std::lock_guard<std::mutex> lock(registry.mutex);
    if (!registry.enabled) return;
    inputs = registry.inputs;
  }
  const NotedInput out = Identify(output);
  for (const NotedInput& in : inputs) {
    if (SameFile(out, in)) {
      throw InputError(output.string() + ": refusing to overwrite the input file " +
                       in.name.string());
    }
  }
}

void CheckNotSameFile(const fs::path& output, const fs::path& input) {
  if (output == "-") return;
  std::error_code ec;
  const bool same = fs::exists(output, ec) && fs::equivalent(output, input, ec);
  if (same || fs::weakly_canonical(output, ec) == fs::weakly_canonical(input, ec)) {
    throw InputError(output.string() + ": refusing to overwrite the input file " + input.string());
  }
}

}  // namespace phongfit
