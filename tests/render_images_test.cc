// Tests of cli/render_images.cc's output names: render numbers its outputs, compare names each
// picture after its view's file, falling back to numbers where two views' files share a name.
#include <gtest/gtest.h>

#include <string>

#include "commands.h"

namespace phongfit {
namespace {

ImageSetSpec ViewsOf(const std::vector<std::string>& files) {
  ImageSetSpec spec;
  for (const std::string& file : files) spec.views.push_back({file, 0, {1.0, 1.0, 1.0}});
  return spec;
}

TEST(OutputNames, RenderNumbersItsOutputs) {
  EXPECT_EQ(NumberedPath("out/c.png", 7), "out/c_007.png");
  EXPECT_EQ(NumberedPath("c.exr", 1234), "c_1234.exr");
}

TEST(OutputNames, ComparePicturesAreNamedAfterTheirViews) {
  // DiLiGenT's views are 001.png … 096.png: a picture of 090.png is c_090.png, not c_089.png.
  const ImageSetSpec diligent = ViewsOf({"/data/ball/001.png", "/data/ball/090.png"});
  EXPECT_EQ(ViewNamedPath("pictures/c.png", diligent, 0), "pictures/c_001.png");
  EXPECT_EQ(ViewNamedPath("pictures/c.png", diligent, 1), "pictures/c_090.png");
  // The stem only: a .exr view gives a .png picture of the same name.
  EXPECT_EQ(ViewNamedPath("c.png", ViewsOf({"a/left.exr", "b/right.png"}), 0), "c_left.png");
  // Two views named alike (in two folders): numbered, as render does.
  const ImageSetSpec twins = ViewsOf({"a/view.png", "b/view.png"});
  EXPECT_EQ(ViewNamedPath("c.png", twins, 0), "c_000.png");
  EXPECT_EQ(ViewNamedPath("c.png", twins, 1), "c_001.png");
}

}  // namespace
}  // namespace phongfit
