// OffsetVotes: a scan's common odometry offset, beyond Algorithm 1's search, on synthetic combs.
#include <doctest/doctest.h>

#include "combmap/registration/offset_votes.hpp"
#include "combmap/registration/testing/synthetic_comb.hpp"

using combmap::Descriptor;
using combmap::registration::CellIndex;
using combmap::registration::CellPoint;
using combmap::registration::OffsetVoteOptions;
using combmap::registration::OffsetVotes;
using namespace combmap::registration::testing;

namespace {

// A whole-scan offset of 7.4 mm (more than a cell): beyond G_threshold, near a lattice alias.
const Eigen::Vector2d kScanOffset(-6.1, 4.2);

// Windows of 40 x 30 mm over the comb, all moved by the scan offset plus per-tile noise.
struct Scan {
  std::vector<std::vector<CellPoint>> tiles;
  std::vector<std::vector<Descriptor>> storage;
  Scan(const Comb& comb, double descriptor_noise, double tile_noise_mm, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0, tile_noise_mm);
    int k = 0;
    for (double y = 20; y + 30 < 170; y += 25)
      for (double x = 20; x + 40 < 300; x += 35, ++k) {
        storage.emplace_back();
        tiles.push_back(View(comb, x, y, 40, 30, kScanOffset + Eigen::Vector2d(noise(rng), noise(rng)), storage.back(),
                             descriptor_noise, seed * 1000 + k));
      }
  }
};

}  // namespace

TEST_CASE("offset votes find a scan offset larger than a cell from the descriptors") {
  const Comb comb(3);
  std::vector<Descriptor> map_storage;
  const CellIndex map(View(comb, 0, 0, 320, 190, {0, 0}, map_storage, 0, 1));
  // Descriptor noise 1.0: a detection's own cell is often not its most similar candidate.
  Scan scan(comb, 1.0, 0.5, 9);
  OffsetVotes votes;
  for (const auto& tile : scan.tiles) votes.Add(map, tile);
  const auto peak = votes.Peak();
  REQUIRE(peak);
  INFO("peak at ", peak->offset_mm.transpose(), " distinctness ", peak->distinctness());
  // The right cell, not a neighbour 5.3 mm away; the per-tile noise (0.5 mm) is left to Algorithm 1.
  CHECK((peak->offset_mm + kScanOffset).norm() < 0.5);
  CHECK(peak->distinctness() > 1.5);
  CHECK(peak->total_votes > 500);
}

TEST_CASE("without descriptors one regular tile cannot tell the offset from its lattice aliases") {
  // The reason the votes are summed over a scan and weighted by descriptors: on a perfect
  // lattice, spatial votes of one tile peak at the truth and at every lattice vector from it.
  const Comb comb(4);
  std::vector<Descriptor> map_storage, tile_storage;
  const CellIndex map(View(comb, 0, 0, 320, 190, {0, 0}, map_storage, 0, 1));
  auto tile = View(comb, 100, 60, 80, 60, kScanOffset, tile_storage, 0, 2);
  for (auto& p : tile) p.descriptor = nullptr;
  OffsetVotes votes;
  votes.Add(map, tile);
  const auto peak = votes.Peak();
  REQUIRE(peak);
  CHECK(peak->distinctness() < 1.1);
  // With descriptors the same tile is unambiguous.
  auto described = View(comb, 100, 60, 80, 60, kScanOffset, tile_storage, 0.3, 2);
  OffsetVotes with_descriptors;
  with_descriptors.Add(map, described);
  REQUIRE(with_descriptors.Peak());
  CHECK((with_descriptors.Peak()->offset_mm + kScanOffset).norm() < 0.1);
  CHECK(with_descriptors.Peak()->distinctness() > 3);
}

TEST_CASE("offset votes: no votes, no peak; options are checked by name") {
  const CellIndex empty(std::vector<CellPoint>{});
  OffsetVotes votes;
  std::vector<CellPoint> one(1);
  votes.Add(empty, one);
  CHECK_FALSE(votes.Peak());
  OffsetVoteOptions o;
  o.bin_mm = 0;
  CHECK_THROWS_WITH_AS(OffsetVotes{o}, doctest::Contains("bin_mm"), std::invalid_argument);
  o.bin_mm = 0.001;
  CHECK_THROWS_WITH_AS(OffsetVotes{o}, doctest::Contains("larger bin"), std::invalid_argument);
}
