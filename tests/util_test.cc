// src/util: the shortest-exact and the brief number formats, the two parallel loops (fixed
// chunks whatever the thread count; the lowest failing item's exception), and the pieces in which
// memory is faulted in on several threads.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "util/format.h"
#include "util/huge_pages.h"
#include "util/parallel.h"

namespace phongfit {
namespace {

TEST(FormatShortest, ReadsBackToTheSameNumber) {
  EXPECT_EQ(FormatShortest(0.1), "0.1");
  EXPECT_EQ(FormatShortest(1.0), "1");
  EXPECT_EQ(FormatShortest(-2.5e-300), "-2.5e-300");
  for (const double x : {0.1 + 0.2, 1.0 / 3.0, std::numeric_limits<double>::denorm_min(),
                         std::numeric_limits<double>::max(), -0.0}) {
    EXPECT_EQ(std::strtod(FormatShortest(x).c_str(), nullptr), x) << FormatShortest(x);
  }
  // A float's shortest form is its own, not the double's.
  EXPECT_EQ(FormatShortest(0.1f), "0.1");
  std::string row = "7";
  AppendShortest(&row, 0.25);
  EXPECT_EQ(row, "70.25");
}

TEST(FormatShort, ThreeSignificantDigits) {
  EXPECT_EQ(FormatShort(3.14159), "3.14");
  EXPECT_EQ(FormatShort(123456.0), "1.23e+05");
  EXPECT_EQ(FormatShort(0.5), "0.5");
}

TEST(ForEachChunk, ChunksDoNotDependOnTheThreadCount) {
  const size_t n = 1003, chunk = 100;
  std::vector<std::vector<size_t>> seen;
  for (const int threads : {1, 3, 8}) {
    std::vector<size_t> begin_of(11, 0);
    std::atomic<size_t> covered{0};
    ForEachChunk(n, chunk, threads, [&](size_t k, size_t begin, size_t end) {
      begin_of[k] = begin;
      covered += end - begin;
    });
    EXPECT_EQ(covered, n) << threads;
    seen.push_back(begin_of);
  }
  EXPECT_EQ(seen[0], seen[1]);
  EXPECT_EQ(seen[0], seen[2]);
  ForEachChunk(0, chunk, 4, [](size_t, size_t, size_t) { FAIL() << "no chunk of nothing"; });
}

TEST(ParallelFor, RethrowsTheLowestFailingItem) {
  std::vector<int> done(50, 0);
  try {
    ParallelFor(done.size(), 4, [&](size_t i) {
      done[i] = 1;
      if (i == 7 || i == 31) throw std::runtime_error("item " + std::to_string(i));
    });
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "item 7");
  }
  // Every item ran: one failure stops none of the others.
  for (int d : done) EXPECT_EQ(d, 1);
  EXPECT_GE(ResolveThreadCount(0), 1);
  EXPECT_EQ(ResolveThreadCount(3), 3);
}

// PrefaultForWriting's pieces, for random spans (and the edge cases: none, less than a huge page,
// huge-page aligned at both ends): each span covered exactly, in order, by pieces of at most the
// size asked, cut only at huge-page boundaries, so that no huge page is faulted by two threads.
TEST(PrefaultPieces, CoverEachSpanCutOnlyAtHugePages) {
  constexpr uintptr_t kPage = 4096, kHuge = uintptr_t{2} << 20, kPiece = uintptr_t{16} << 20;
  const unsigned seed = std::random_device{}();
  std::cout << "seed " << seed << "\n";
  std::mt19937_64 rng(seed);
  std::vector<PageSpan> spans = {{},
                                 {kHuge, kHuge},
                                 {kHuge + kPage, kHuge + 5 * kPage},
                                 {8 * kHuge, 16 * kHuge},
                                 {kHuge - kPage, kHuge + kPage}};
  for (int i = 0; i < 200; ++i) {
    const uintptr_t first = (rng() % (uintptr_t{1} << 24)) * kPage;
    spans.push_back({first, first + (rng() % 40000) * kPage});  // up to 156 MiB
  }
  const std::vector<PageSpan> pieces = PrefaultPieces(spans, kPiece);
  size_t next = 0;
  for (const PageSpan& span : spans) {
    SCOPED_TRACE("seed " + std::to_string(seed) + ", span " + std::to_string(span.first) + " … " +
                 std::to_string(span.last));
    for (uintptr_t at = span.first; at < span.last; ++next) {
      ASSERT_LT(next, pieces.size());
      const PageSpan& piece = pieces[next];
      ASSERT_EQ(piece.first, at);
      ASSERT_GT(piece.last, piece.first);
      ASSERT_LE(piece.last, span.last);
      EXPECT_LE(piece.last - piece.first, kPiece);
      if (piece.last != span.last) {
        EXPECT_EQ(piece.last % kHuge, 0u);
        // As long as it can be: the next boundary would take it over the size.
        EXPECT_GT(piece.last + kHuge - piece.first, kPiece);
      }
      at = piece.last;
    }
  }
  EXPECT_EQ(next, pieces.size());
}

}  // namespace
}  // namespace phongfit
