// math.hpp: the angle wraps. Their fast path (an angle already in range skips
// fmod) must give the very same doubles as the fmod form, everywhere.
#include "lanefree/math.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

namespace lanefree {
namespace {

// the forms used before the fast path (decisions.md D81)
double wrap_pi_fmod(double a) {
  a = std::fmod(a + kPi, kTwoPi);
  if (a <= 0.0) a += kTwoPi;
  return a - kPi;
}
double wrap_2pi_fmod(double a) {
  a = std::fmod(a, kTwoPi);
  if (a < 0.0) a += kTwoPi;
  if (a >= kTwoPi) a -= kTwoPi;
  return a;
}

std::uint64_t bits(double x) { return std::bit_cast<std::uint64_t>(x); }

std::vector<double> angles() {
  std::vector<double> a = {0.0,
                           -0.0,
                           kPi,
                           -kPi,
                           kTwoPi,
                           -kTwoPi,
                           0.5 * kPi,
                           -0.5 * kPi,
                           1e-300,
                           -1e-300,
                           1e-20,
                           -1e-20,
                           3.0 * kPi,
                           -3.0 * kPi,
                           1e6,
                           -1e6,
                           4.9e-324,
                           std::nextafter(kPi, 0.0),
                           std::nextafter(kPi, 4.0),
                           std::nextafter(-kPi, 0.0),
                           std::nextafter(-kPi, -4.0),
                           std::nextafter(kTwoPi, 0.0),
                           std::nextafter(kTwoPi, 7.0),
                           std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity()};
  std::mt19937_64 rng(81);
  std::uniform_real_distribution<double> near(-4.0 * kPi, 4.0 * kPi);
  std::uniform_real_distribution<double> far(-1e4, 1e4);
  for (int k = 0; k < 100000; ++k) a.push_back(near(rng));
  for (int k = 0; k < 10000; ++k) a.push_back(far(rng));
  return a;
}

TEST(MathWrap, WrapPiIsTheFmodFormBitForBit) {
  for (const double a : angles()) EXPECT_EQ(bits(wrap_pi(a)), bits(wrap_pi_fmod(a))) << a;
  EXPECT_TRUE(std::isnan(wrap_pi(std::numeric_limits<double>::quiet_NaN())));
}

TEST(MathWrap, Wrap2PiIsTheFmodFormBitForBit) {
  for (const double a : angles()) EXPECT_EQ(bits(wrap_2pi(a)), bits(wrap_2pi_fmod(a))) << a;
  EXPECT_TRUE(std::isnan(wrap_2pi(std::numeric_limits<double>::quiet_NaN())));
}

TEST(MathWrap, Ranges) {
  for (const double a : angles()) {
    if (!std::isfinite(a)) continue;
    const double w = wrap_pi(a);
    EXPECT_GT(w, -kPi - 1e-15) << a;
    EXPECT_LE(w, kPi) << a;
    const double u = wrap_2pi(a);
    EXPECT_GE(u, 0.0) << a;
    EXPECT_LT(u, kTwoPi) << a;
  }
}

}  // namespace
}  // namespace lanefree
