// Files written so that nothing is lost: every output goes to a temporary file beside its target
// (created exclusively, under a name no other process can predict) and is renamed into place only
// once it is complete and synced to disk, so a failed or interrupted run, or a power cut, never
// leaves a truncated file and never replaces a good one.
#ifndef PHONGFIT_SRC_FILE_UTIL_H_
#define PHONGFIT_SRC_FILE_UTIL_H_

#include <filesystem>
#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

namespace phongfit {

// Calls write(stream) on a temporary file beside `path`, syncs it to disk, then renames it to
// `path`. The path "-" writes to standard output instead. Throws InputError (naming the path and,
// where the system gave one, its reason: "cannot open for writing: Permission denied", "write
// failed: No space left on device") when the file cannot be written; an exception thrown by
// `write` leaves `path` as it was.
void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write);

// For writers that need a file name (image encoders): a temporary path beside the target that
// Commit() renames into place; the destructor removes it if Commit() was never called.
class AtomicOutputPath {
 public:
  explicit AtomicOutputPath(std::filesystem::path target);
  ~AtomicOutputPath();
  AtomicOutputPath(const AtomicOutputPath&) = delete;
  AtomicOutputPath& operator=(const AtomicOutputPath&) = delete;

  const std::filesystem::path& temporary() const { return temporary_; }
  // Syncs the temporary to disk, renames it into place and syncs the directory; throws InputError
  // naming the target and errno's reason.
  void Commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path temporary_;
  int fd_ = -1;  // the temporary, created with O_EXCL, kept open to sync it
  bool committed_ = false;
};

// Several outputs of one command that land together or not at all: each is written to its
// temporary when added (an error then leaves every target as it was), and Commit() renames them
// into place only once all are complete. Standard output ("-") is written at Commit too.
//
// No two outputs of a set may be one file (the second would replace the first): Add and AddPath
// throw InputError "PATH: the ROLE would replace the FIRST ROLE, written to FIRST PATH by this
// run", recognising the file as CheckNotAnInput does (any spelling, a link). `role` says what the
// output is, with the flag that names it: "material (-o)", "mtl export (--export mtl)". Two Adds
// of the same bytes to one file lose nothing (the glTF and the MTL export of a material share its
// textures): the second is not written again. Standard output and a device (/dev/null) take any
// number of outputs: they are written to, in order, never replaced.
class OutputSet {
 public:
  void Add(const std::filesystem::path& path, const std::function<void(std::ostream&)>& write,
           const std::string& role = "output");
  // A temporary for writers that need a file name (image encoders), renamed at Commit().
  AtomicOutputPath& AddPath(const std::filesystem::path& path, const std::string& role = "output");
  void Commit();

 private:
  struct Claimed {
    std::filesystem::path path;
    std::string role;
    std::filesystem::path temporary;  // what Add wrote; empty for AddPath's (written after)
  };
  // The output added before whose file `path` is, or null.
  const Claimed* FindClaimed(const std::filesystem::path& path) const;

  std::vector<Claimed> claimed_;
  std::vector<std::unique_ptr<AtomicOutputPath>> files_;
  std::vector<std::pair<std::filesystem::path, std::function<void(std::ostream&)>>> devices_;
  std::string standard_output_;
};

// Makes SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGPIPE, SIGXFSZ and SIGALRM remove the temporary files
// of the outputs being written before the process dies of the signal as it would have, so an
// interrupted run leaves neither a partial output nor a stray temporary. For main(): the library
// installs no handler by itself.
void RemoveTemporariesOnSignal();

// Reads a whole text file; throws InputError naming the path if it cannot.
std::string ReadTextFile(const std::filesystem::path& path);

// Throws InputError if `output` names the same file as `input` (both may not exist yet): for two
// outputs of one run that must differ. An output against the inputs is CheckNotAnInput's.
void CheckNotSameFile(const std::filesystem::path& output, const std::filesystem::path& input);

// The inputs of a run, so that no output replaces one, whatever its name: the check is made in one
// place, where every output is created (WriteFileAtomically, AtomicOutputPath, OutputSet, and so
// every writer of the tool), against every file the run noted as an input. The readers note what
// they open (ReadTextFile, the samples CSV, ReadImage, the DiLiGenT lists); a command notes what
// it must not replace without reading it (the views render would write beside). The same file is
// recognised by its identity (device and inode: any spelling, a symbolic or a hard link) and, for
// a name that does not exist yet, by its normalised absolute path. Off until GuardInputs() is
// called (main() does, first): a program that uses the library to read a file and write it back
// keeps doing so. Thread-safe.
void GuardInputs();
void NoteInput(const std::filesystem::path& input);
// Throws InputError "OUTPUT: refusing to overwrite the input file INPUT" if `output` is a noted
// input; "-" (standard output) never is.
void CheckNotAnInput(const std::filesystem::path& output);

}  // namespace phongfit

#endif  // PHONGFIT_SRC_FILE_UTIL_H_
