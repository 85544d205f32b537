// A disk that fills during a run (issue 12): every output the run would replace is left as it
// was, the message names the file and the reason, the exit code is 2, and no temporary is left
// behind. On a tmpfs of 64 KiB that the test mounts (as root with the right to mount; elsewhere the
// test is skipped and says why): a disk with no room at all, and a disk with room for one file of
// a run that writes three (fit -o out.json --export mtl --export gl: all or none).
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "process_util.h"
#include "test_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
using testing::RunPhongfit;
using testing::RunResult;
using testing::ScratchDir;

const fs::path kData = fs::path(PHONGFIT_SOURCE_DIR) / "data";

class DiskFullTest : public ::testing::Test {
 protected:
  void SetUp() override {
    disk_ = dir_.path() / "disk";
    fs::create_directory(disk_);
    if (::mount("tmpfs", disk_.c_str(), "tmpfs", 0, "size=64k") != 0) {
      GTEST_SKIP() << "cannot mount a small tmpfs here (" << std::strerror(errno)
                   << "; needs root and the right to mount): the full-disk runs are not checked";
    }
    mounted_ = true;
    fs::copy_file(kData / "example/material.json", dir_.path() / "material.json");
    fs::copy_file(kData / "example/scene.json", dir_.path() / "scene.json");
    const RunResult synth = RunPhongfit(
        {"synth", "scene.json", "-m", "material.json", "-n", "2000", "-o", "samples.csv"},
        {dir_.path()});
    ASSERT_EQ(synth.exit_code, 0) << synth.err;
    // The outputs of an earlier run, which a failed run must leave as they are.
    std::ofstream(disk_ / "out.json") << "{\"an earlier\": \"result\"}\n";
    std::ofstream(disk_ / "out.mtl") << "# an earlier export\n";
  }
  void TearDown() override {
    if (mounted_) ::umount(disk_.c_str());
  }

  // Fills the disk but for `room` bytes (rounded down to whole pages, tmpfs' unit).
  void FillLeaving(size_t room) {
    struct statvfs disk {};
    ASSERT_EQ(::statvfs(disk_.c_str(), &disk), 0);
    const size_t free_bytes = static_cast<size_t>(disk.f_bavail) * disk.f_frsize;
    ASSERT_GE(free_bytes, room);
    const std::string filler(free_bytes - room, 'x');
    std::ofstream out(disk_ / "filler", std::ios::binary);
    out << filler;
    out.close();
    ASSERT_TRUE(out.good());
  }

  // Runs `args` in the scratch folder; it must fail with exit 2, name `file` and the disk being
  // full, and leave the disk's files byte for byte as they were (no temporary added).
  void ExpectNothingReplaced(const std::vector<std::string>& args, const std::string& file) {
    const auto before = testing::SnapshotFiles(disk_);
    const RunResult run = RunPhongfit(args, {dir_.path()});
    EXPECT_EQ(run.exit_code, 2) << run.err;
    EXPECT_NE(run.err.find(file), std::string::npos) << run.err;
    EXPECT_NE(run.err.find("No space left on device"), std::string::npos) << run.err;
    EXPECT_EQ(testing::SnapshotFiles(disk_), before);
  }

  ScratchDir dir_;
  fs::path disk_;
  bool mounted_ = false;
};

TEST_F(DiskFullTest, NoRoomAtAll) {
  FillLeaving(0);
  ExpectNothingReplaced(
      {"fit", "scene.json", "--samples", "samples.csv", "-q", "-o", "disk/out.json"},
      "disk/out.json");
}

TEST_F(DiskFullTest, RoomForOneOfThreeOutputs) {
  // One page: the material JSON (about 1.5 KB) fits, the second file does not.
  FillLeaving(4096);
  ExpectNothingReplaced({"fit", "scene.json", "--samples", "samples.csv", "-q", "-o",
                         "disk/out.json", "--export", "mtl", "--export", "gl"},
                        "disk/out.");
}

}  // namespace
}  // namespace phongfit
