// Helpers for the tests that run the real command line: a scratch folder and one way to run
// `phongfit ARGS`, capturing the exit code (or the signal that ended it) and both output streams.
// Standard input is /dev/null and standard error a file, never a terminal (bad_input_test.cc
// runs it on a pseudo-terminal itself).
#ifndef PHONGFIT_TESTS_PROCESS_UTIL_H_
#define PHONGFIT_TESTS_PROCESS_UTIL_H_

#include <fcntl.h>
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "file_util.h"

namespace phongfit::testing {

// A fresh folder, removed with everything in it when the object goes.
class ScratchDir {
 public:
  ScratchDir() {
    std::string pattern = (std::filesystem::path(::testing::TempDir()) / "phongfit.XXXXXX");
    if (::mkdtemp(pattern.data()) == nullptr) ADD_FAILURE() << "mkdtemp failed";
    path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// Every regular file under `dir`, by its name relative to `dir`, with its bytes: what a refused
// run must leave as it was.
inline std::map<std::string, std::string> SnapshotFiles(const std::filesystem::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file()) {
      files[entry.path().lexically_relative(dir).string()] = ReadTextFile(entry.path());
    }
  }
  return files;
}

struct RunResult {
  int exit_code = -1;  // -1 if killed by a signal
  int signal = 0;      // the signal that killed it, or 0
  std::string out;     // standard output
  std::string err;     // standard error
};

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif

struct RunOptions {
  std::filesystem::path cwd;  // empty: the test's own
  // Allocations larger than this fail in the child (RLIMIT_AS; under AddressSanitizer, which
  // needs a vast address space, its own allocation limit instead).
  std::optional<size_t> memory_limit_mb;
  std::function<void(pid_t)> while_alive;  // called once the child runs, before waiting
};

// Runs `argv` (argv[0] the program's path), capturing its output.
inline RunResult RunProcess(std::vector<std::string> argv_strings, const RunOptions& options) {
  char out_name[] = "/tmp/phongfit_out_XXXXXX";
  char err_name[] = "/tmp/phongfit_err_XXXXXX";
  const int out_fd = ::mkstemp(out_name);
  const int err_fd = ::mkstemp(err_name);
  std::vector<char*> argv;
  for (std::string& a : argv_strings) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(out_fd, STDOUT_FILENO);
    ::dup2(err_fd, STDERR_FILENO);
    const int null_fd = ::open("/dev/null", O_RDONLY);
    ::dup2(null_fd, STDIN_FILENO);
    if (!options.cwd.empty() && ::chdir(options.cwd.c_str()) != 0) ::_exit(126);
    // The signals a test sends must do what they do by default, whatever ctest inherited.
    for (const int s : {SIGINT, SIGTERM, SIGHUP}) std::signal(s, SIG_DFL);
    if (options.memory_limit_mb && kAddressSanitizer) {
      const std::string asan = "allocator_may_return_null=1:max_allocation_size_mb=" +
                               std::to_string(*options.memory_limit_mb);
      ::setenv("ASAN_OPTIONS", asan.c_str(), 1);
    } else if (options.memory_limit_mb) {
      const rlim_t bytes = rlim_t{*options.memory_limit_mb} << 20;
      const rlimit limit{bytes, bytes};
      ::setrlimit(RLIMIT_AS, &limit);
    }
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  if (options.while_alive) options.while_alive(pid);
  int status = 0;
  ::waitpid(pid, &status, 0);
  RunResult result;
  if (WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) result.signal = WTERMSIG(status);
  ::close(out_fd);
  ::close(err_fd);
  result.out = ReadTextFile(out_name);
  result.err = ReadTextFile(err_name);
  ::unlink(out_name);
  ::unlink(err_name);
  return result;
}

// Runs `phongfit args` (without the program name; no shell between).
inline RunResult RunPhongfit(const std::vector<std::string>& args, const RunOptions& options = {}) {
  std::vector<std::string> argv = {PHONGFIT_BINARY};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunProcess(std::move(argv), options);
}

// Runs `phongfit ARGS` in `cwd` with ARGS one command line, as a shell splits it (quote paths
// with spaces): for the tests that write their commands as text.
inline RunResult RunPhongfitShell(const std::filesystem::path& cwd, const std::string& args) {
  RunOptions options;
  options.cwd = cwd;
  return RunProcess({"/bin/sh", "-c", "exec '" PHONGFIT_BINARY "' " + args}, options);
}

// An importer's round trip: the scene at dir/scene.json rendered into its own views with the
// material `truth_json` (written to dir/truth.json) by `render --into-scene`, then fitted to
// dir/fit.json. Returns the first step that failed, with its standard error; "" where both ran.
inline std::string RenderIntoSceneAndFit(const std::filesystem::path& dir,
                                         const std::string& truth_json) {
  const std::string scene = (dir / "scene.json").string(), truth = (dir / "truth.json").string();
  if (!(std::ofstream(truth) << truth_json)) return "cannot write " + truth;
  RunResult run = RunPhongfit({"render", scene, "-m", truth, "--into-scene"});
  if (run.exit_code != 0) return "render: " + run.err;
  run = RunPhongfit({"fit", scene, "-q", "-o", (dir / "fit.json").string()});
  if (run.exit_code != 0) return "fit: " + run.err;
  return "";
}

}  // namespace phongfit::testing

#endif  // PHONGFIT_TESTS_PROCESS_UTIL_H_
