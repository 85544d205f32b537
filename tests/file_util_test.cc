#include "file_util.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "phongfit/core/error.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;

class FileUtilTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string name = (fs::temp_directory_path() / "phongfit_file_util_XXXXXX").string();
    dir_ = ::mkdtemp(name.data());
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Read(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
  }
  size_t NumFiles() {
    return std::distance(fs::directory_iterator(dir_), fs::directory_iterator());
  }
  fs::path dir_;
};

TEST_F(FileUtilTest, WritesAndReplaces) {
  const fs::path target = dir_ / "out.txt";
  WriteFileAtomically(target, [](std::ostream& out) { out << "first"; });
  WriteFileAtomically(target, [](std::ostream& out) { out << "second"; });
  EXPECT_EQ(Read(target), "second");
  EXPECT_EQ(NumFiles(), 1u);
}

TEST_F(FileUtilTest, WriterThatFailsHalfWayLeavesTheOldFileAndNoTemporary) {
  const fs::path target = dir_ / "out.txt";
  WriteFileAtomically(target, [](std::ostream& out) { out << "good"; });
  EXPECT_THROW(WriteFileAtomically(target,
                                   [](std::ostream& out) {
                                     out << std::string(1 << 20, 'x');
                                     throw std::runtime_error("failed mid-way");
                                   }),
               std::runtime_error);
  EXPECT_EQ(Read(target), "good");
  EXPECT_EQ(NumFiles(), 1u);
}

TEST_F(FileUtilTest, RefusesADirectoryAndAMissingDirectory) {
  try {
    WriteFileAtomically(dir_, [](std::ostream& out) { out << "x"; });
    FAIL() << "wrote over a directory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
  EXPECT_THROW(WriteFileAtomically(dir_ / "no" / "x.txt", [](std::ostream&) {}), InputError);
  EXPECT_EQ(NumFiles(), 0u);
}

TEST_F(FileUtilTest, AtomicOutputPathRemovesItsTemporaryUnlessCommitted) {
  const fs::path target = dir_ / "image.exr";
  {
    AtomicOutputPath out(target);
    std::ofstream(out.temporary()) << "partial";
  }
  EXPECT_EQ(NumFiles(), 0u);
  {
    AtomicOutputPath out(target);
    std::ofstream(out.temporary()) << "whole";
    out.Commit();
  }
  EXPECT_EQ(Read(target), "whole");
  EXPECT_EQ(NumFiles(), 1u);
}

TEST_F(FileUtilTest, ReadTextFileNamesThePath) {
  try {
    ReadTextFile(dir_ / "missing.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.json: cannot open for reading"),
              std::string::npos);
  }
  EXPECT_THROW(ReadTextFile(dir_), InputError);
}

TEST_F(FileUtilTest, SameFileUnderAnotherName) {
  const fs::path input = dir_ / "in.csv";
  std::ofstream(input) << "x";
  fs::create_symlink(input, dir_ / "link.csv");
  EXPECT_THROW(CheckNotSameFile(dir_ / "." / "in.csv", input), InputError);
  EXPECT_THROW(CheckNotSameFile(dir_ / "link.csv", input), InputError);
  EXPECT_NO_THROW(CheckNotSameFile(dir_ / "out.csv", input));
  EXPECT_NO_THROW(CheckNotSameFile("-", input));
}

TEST_F(FileUtilTest, WithoutGuardInputsAFileReadMayBeWrittenBack) {
  // The input guard is the command line's (main() calls GuardInputs): a program using the library
  // reads a file and writes it back as before. The guard itself: overwrite_input_test.cc.
  const fs::path path = dir_ / "material.json";
  WriteFileAtomically(path, [](std::ostream& out) { out << "old"; });
  EXPECT_EQ(ReadTextFile(path), "old");
  EXPECT_NO_THROW(CheckNotAnInput(path));
  WriteFileAtomically(path, [](std::ostream& out) { out << "new"; });
  EXPECT_EQ(ReadTextFile(path), "new");
}

TEST_F(FileUtilTest, TemporariesAreExclusiveAndUnpredictable) {
  const fs::path target = dir_ / "out.json";
  AtomicOutputPath a(target), b(target);
  EXPECT_NE(a.temporary(), b.temporary());
  EXPECT_TRUE(fs::exists(a.temporary()));  // created (O_EXCL) at once, not when first written
  EXPECT_NE(a.temporary().string().find("out.json.tmp."), std::string::npos) << a.temporary();
  // Beyond the process id: a name another process could not have guessed.
  EXPECT_NE(a.temporary().string(), target.string() + ".tmp." + std::to_string(::getpid()));
}

TEST_F(FileUtilTest, OutputsGetTheUmasksModeNotAPrivateOne) {
  const mode_t previous = ::umask(022);
  WriteFileAtomically(dir_ / "out.txt", [](std::ostream& out) { out << "x"; });
  ::umask(previous);
  EXPECT_EQ(fs::status(dir_ / "out.txt").permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read |
                fs::perms::others_read);
}

TEST_F(FileUtilTest, AnEmptyFileNameIsAClearError) {
  try {
    WriteFileAtomically("", [](std::ostream& out) { out << "x"; });
    FAIL() << "wrote to an empty name";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("output file name is empty"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(AtomicOutputPath(""), InputError);
}

TEST_F(FileUtilTest, AFailedWriteNamesTheSystemsReason) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full on this machine";
  try {
    WriteFileAtomically("/dev/full", [](std::ostream& out) { out << std::string(1 << 20, 'x'); });
    FAIL() << "a write to /dev/full succeeded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("write failed: No space left on device"),
              std::string::npos)
        << e.what();
  }
  const fs::path locked = dir_ / "locked";
  fs::create_directory(locked);
  fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
  if (::geteuid() != 0) {  // root writes anywhere
    try {
      WriteFileAtomically(locked / "out.txt", [](std::ostream& out) { out << "x"; });
      FAIL() << "wrote into a read-only directory";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("cannot open for writing: Permission denied"),
                std::string::npos)
          << e.what();
    }
  }
  fs::permissions(locked, fs::perms::owner_all);
}

TEST_F(FileUtilTest, AnOutputSetLandsWhollyOrNotAtAll) {
  const fs::path a = dir_ / "a.json", b = dir_ / "b.mtl";
  WriteFileAtomically(a, [](std::ostream& out) { out << "old a"; });
  {
    OutputSet set;
    set.Add(a, [](std::ostream& out) { out << "new a"; });
    EXPECT_THROW(set.Add(b,
                         [](std::ostream& out) {
                           out << "half";
                           throw InputError("the second output failed");
                         }),
                 InputError);
  }  // never committed
  EXPECT_EQ(Read(a), "old a");
  EXPECT_FALSE(fs::exists(b));
  EXPECT_EQ(NumFiles(), 1u);  // no temporary left
  {
    OutputSet set;
    set.Add(a, [](std::ostream& out) { out << "new a"; });
    EXPECT_THROW(set.Add(dir_ / "missing" / "b.mtl", [](std::ostream& out) { out << "b"; }),
                 InputError);
  }
  EXPECT_EQ(Read(a), "old a");
  OutputSet set;
  set.Add(a, [](std::ostream& out) { out << "new a"; });
  set.Add(b, [](std::ostream& out) { out << "new b"; });
  EXPECT_EQ(Read(a), "old a");  // nothing lands before Commit
  set.Commit();
  EXPECT_EQ(Read(a), "new a");
  EXPECT_EQ(Read(b), "new b");
  EXPECT_EQ(NumFiles(), 2u);
}

// Two outputs of one set that are one file, by any spelling (another path to it, a link to its
// folder, a hard link to it), are refused at the second, naming the file, and nothing lands: the
// second replaced the first. The same bytes twice, standard output and a device are taken.
TEST_F(FileUtilTest, AnOutputSetRefusesTwoOutputsOfOneFile) {
  const fs::path a = dir_ / "x.mtl";
  fs::create_directories(dir_ / "sub");
  fs::create_directory_symlink(dir_, dir_ / "folder_link");
  const fs::path missing_spellings[] = {a, dir_ / "sub" / ".." / "x.mtl",
                                        dir_ / "folder_link" / "x.mtl",
                                        fs::relative(a, fs::current_path())};
  for (const fs::path& again : missing_spellings) {
    SCOPED_TRACE(again.string());
    ASSERT_FALSE(fs::exists(a));
    OutputSet set;
    set.Add(a, [](std::ostream& out) { out << "material"; });
    try {
      set.Add(again, [](std::ostream& out) { out << "export"; });
      ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind(again.string() + ": ", 0), 0u) << e.what();
      EXPECT_NE(std::string(e.what()).find(a.string()), std::string::npos) << e.what();
    }
  }
  EXPECT_FALSE(fs::exists(a));
  EXPECT_EQ(NumFiles(), 2u);  // sub and folder_link: no temporary left
  // An existing file and a hard link to it.
  WriteFileAtomically(a, [](std::ostream& out) { out << "old"; });
  fs::create_hard_link(a, dir_ / "hard.mtl");
  {
    OutputSet set;
    set.Add(a, [](std::ostream& out) { out << "material"; });
    EXPECT_THROW(set.Add(dir_ / "hard.mtl", [](std::ostream& out) { out << "export"; }),
                 InputError);
  }
  EXPECT_EQ(Read(a), "old");
  // The same bytes twice (two exports' one texture) lose nothing: written once.
  OutputSet set;
  set.Add(a, [](std::ostream& out) { out << "texture"; });
  set.Add(dir_ / "sub" / ".." / "x.mtl", [](std::ostream& out) { out << "texture"; });
  for (const char* shared : {"-", "-", "/dev/null", "/dev/null"}) {
    set.Add(shared, [](std::ostream& out) { out << ""; });
  }
  set.Commit();
  EXPECT_EQ(Read(a), "texture");
}

}  // namespace
}  // namespace phongfit
