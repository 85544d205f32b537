// Image inputs that cannot be used get a message naming the file and what is wrong, exit code 2,
// and no output: a view of the wrong size, a truncated file, a missing one; check finds the same.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "phongfit/image/image_io.h"
#include "process_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;

class ImageErrorsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // One folder a test: ctest runs the tests of this file in parallel processes.
    dir_ = fs::temp_directory_path() /
           (std::string("phongfit_image_errors_test_") +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A one-view 16×16 scene whose view is `file`.
  fs::path Scene(const std::string& file) {
    const fs::path path = dir_ / "scene.json";
    std::ofstream(path) << R"({"lights": [{"position": [2, 3, 4, 1]}],
      "images": {"size": [16, 16], "views": [{"file": ")"
                        << file << R"(", "light": 0}],
      "camera": {"orthographic": {"direction": [0, 0, 1]}},
      "geometry": {"sphere": {"center_px": [7.5, 7.5], "radius_px": 7}}}})";
    return path;
  }

  // Runs fit on `scene`; returns the exit code and leaves stderr in err_.
  int Fit(const fs::path& scene) {
    return Run("fit " + scene.string() + " -q -o " + (dir_ / "out.json").string());
  }
  // Runs check on `scene` (which reads it as fit does, without fitting): the same.
  int Check(const fs::path& scene) { return Run("check -q " + scene.string()); }

  int Run(const std::string& args) {
    const testing::RunResult run = testing::RunPhongfitShell(dir_, args);
    err_ = run.err;
    return run.exit_code;
  }

  // The line phongfit printed for the error.
  std::string ErrorLine() const {
    const size_t begin = err_.find("phongfit: error:");
    return begin == std::string::npos ? "" : err_.substr(begin, err_.find('\n', begin) - begin);
  }

  void WritePng(const std::string& name, int width, int height) {
    ImageRgb image;
    image.Resize(width, height);
    for (float& v : image.rgb) v = 0.5f;
    WriteIntegerImage(dir_ / name, image, 8);
  }

  fs::path dir_;
  std::string err_;
};

TEST_F(ImageErrorsTest, WrongSizeNamesFileAndSizes) {
  WritePng("small.png", 8, 8);
  EXPECT_EQ(Fit(Scene("small.png")), 2);
  EXPECT_NE(err_.find("small.png"), std::string::npos) << err_;
  EXPECT_NE(err_.find("8x8"), std::string::npos) << err_;
  EXPECT_NE(err_.find("16x16"), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(dir_ / "out.json"));
}

TEST_F(ImageErrorsTest, TruncatedFileIsReported) {
  WritePng("whole.png", 16, 16);
  std::ifstream in(dir_ / "whole.png", std::ios::binary);
  const std::string bytes(std::istreambuf_iterator<char>(in), {});
  std::ofstream(dir_ / "cut.png", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_EQ(Fit(Scene("cut.png")), 2);
  EXPECT_NE(err_.find("cut.png: cannot decode"), std::string::npos) << err_;
  // No line of OpenCV's log (libpng's own "libpng error: Read Error" still comes before: the
  // library prints it itself, past OpenCV's log level).
  EXPECT_EQ(err_.find("WARN"), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(dir_ / "out.json"));
}

TEST_F(ImageErrorsTest, MissingFileIsReported) {
  EXPECT_EQ(Fit(Scene("nowhere.png")), 2);
  // The scene file and the entry that named the image, then the image and what is wrong with it;
  // nothing of OpenCV's own log before it.
  EXPECT_EQ(err_.rfind("phongfit: error: ", 0), 0u) << err_;
  EXPECT_NE(err_.find("scene.json: images.views[0].file: "), std::string::npos) << err_;
  EXPECT_NE(err_.find("nowhere.png: no such file\n"), std::string::npos) << err_;
  EXPECT_EQ(err_.find("WARN"), std::string::npos) << err_;
}

TEST_F(ImageErrorsTest, CheckReadsTheImagesAsFitDoes) {
  // A view missing, of the wrong size, cut short: check refuses each with fit's message.
  WritePng("small.png", 8, 8);
  WritePng("whole.png", 16, 16);
  std::ifstream in(dir_ / "whole.png", std::ios::binary);
  const std::string bytes(std::istreambuf_iterator<char>(in), {});
  std::ofstream(dir_ / "cut.png", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  for (const std::string view : {"nowhere.png", "small.png", "cut.png"}) {
    const fs::path scene = Scene(view);
    ASSERT_EQ(Fit(scene), 2) << view;
    const std::string fit_error = ErrorLine();
    EXPECT_EQ(Check(scene), 2) << view << ": " << err_;
    EXPECT_EQ(ErrorLine(), fit_error);
    EXPECT_NE(fit_error.find(view), std::string::npos) << fit_error;
  }
  EXPECT_EQ(Check(Scene("whole.png")), 0) << err_;
}

}  // namespace
}  // namespace phongfit
