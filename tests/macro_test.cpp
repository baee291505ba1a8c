// The macroscopic observer (macro.hpp) on hand-made vehicle tracks: detector
// placement, counter-clockwise crossings inside the ring only, time averages,
// exits and releases per sample, the partial last sample, and macro.csv.
#include "lanefree/macro.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

namespace lanefree {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDt = 0.5;

// a ring from 20 m to 30 m with four detectors at 45, 135, -135 and -45 deg
MacroLayout layout() {
  MacroLayout l;
  l.inner_radius = 20.0;
  l.outer_radius = 30.0;
  l.detector_angles = detector_angles(std::vector<double>{0.0, 0.5 * kPi, kPi, 1.5 * kPi});
  return l;
}

MacroVehicle polar(int id, double r, double phi, double v) {
  return {id, r * std::cos(phi), r * std::sin(phi), v};
}

// feeds frames t = 0, dt, 2 dt, ...; frame k holds vehicles(k)
template <class Fn>
MacroObserver feed(int frames, double interval, Fn vehicles,
                   std::vector<int> queues = {0, 0, 0, 0}) {
  MacroObserver obs(layout(), interval, kDt, 4);
  for (int k = 0; k < frames; ++k) {
    std::vector<MacroVehicle> vs = vehicles(k);
    MacroFrame f;
    f.t = k * kDt;
    f.vehicles = vs;
    f.queues = queues;
    obs.observe(f);
  }
  const std::vector<MacroVehicle> end = vehicles(frames);
  obs.finish(frames * kDt, end);
  return obs;
}

TEST(MacroDetectors, MidpointsBetweenConsecutiveAxes) {
  const auto a = detector_angles(std::vector<double>{0.0, 0.5 * kPi, kPi, 1.5 * kPi});
  ASSERT_EQ(a.size(), 4U);
  EXPECT_NEAR(a[0], 0.25 * kPi, 1e-12);
  EXPECT_NEAR(a[1], 0.75 * kPi, 1e-12);
  EXPECT_NEAR(a[2], -0.75 * kPi, 1e-12);  // wrapped to (-pi, pi]
  EXPECT_NEAR(a[3], -0.25 * kPi, 1e-12);
  // unevenly spaced and unsorted axes: detector k sits counter-clockwise of branch k
  const auto b = detector_angles(std::vector<double>{kPi, 0.0, 0.2 * kPi});
  EXPECT_NEAR(b[0], -0.5 * kPi, 1e-12);  // between 180 and 360 deg
  EXPECT_NEAR(b[1], 0.1 * kPi, 1e-12);
  EXPECT_NEAR(b[2], 0.6 * kPi, 1e-12);
  // one branch: the detector is opposite it
  const auto c = detector_angles(std::vector<double>{0.5 * kPi});
  EXPECT_NEAR(std::abs(c[0]), 0.5 * kPi, 1e-12);
  EXPECT_NEAR(c[0], -0.5 * kPi, 1e-12);
}

TEST(MacroObserver, OneLapCrossesEveryDetectorOnce) {
  // 200 steps of 0.02 pi rad: two laps
  auto obs = feed(200, 100.0, [](int k) {
    return std::vector<MacroVehicle>{polar(0, 25.0, 0.02 * kPi * k, 5.0)};
  });
  ASSERT_EQ(obs.samples().size(), 1U);
  const MacroSample& s = obs.samples()[0];
  EXPECT_EQ(s.steps, 200);
  EXPECT_DOUBLE_EQ(s.t_end, 100.0);
  // two laps: each detector twice (the last step's crossing, if any, comes from finish)
  ASSERT_EQ(s.crossings.size(), 4U);
  for (auto c : s.crossings) EXPECT_EQ(c, 2);
  EXPECT_DOUBLE_EQ(s.flow_vph(), 2.0 * 3600.0 / 100.0);
  EXPECT_DOUBLE_EQ(s.on_ring, 1.0);
  EXPECT_DOUBLE_EQ(s.mean_speed(), 5.0);
  EXPECT_EQ(s.entered, 1);  // appeared on the ring
}

TEST(MacroObserver, ClockwiseAndOffRingCrossingsDoNotCount) {
  auto obs = feed(100, 100.0, [](int k) {
    return std::vector<MacroVehicle>{
        polar(0, 25.0, -0.02 * kPi * k, 5.0),  // clockwise, on the ring
        polar(1, 35.0, 0.02 * kPi * k, 5.0),   // counter-clockwise, outside the outer circle
        polar(2, 15.0, 0.02 * kPi * k, 5.0),   // counter-clockwise, on the island
    };
  });
  ASSERT_EQ(obs.samples().size(), 1U);
  const MacroSample& s = obs.samples()[0];
  ASSERT_EQ(s.crossings.size(), 4U);
  for (auto c : s.crossings) EXPECT_EQ(c, 0);
  EXPECT_DOUBLE_EQ(s.on_ring, 1.0);
  EXPECT_DOUBLE_EQ(s.on_network, 3.0);
  EXPECT_EQ(s.on_ring_start, 1);
}

TEST(MacroObserver, RingCountAtTheSampleStartIsItsFirstStep) {
  // D31: 1 vehicle on the ring for the first 5 steps of each 10-step sample, 3 for
  // the rest; a sample's on_roundabout_start is its first step's count (1), its
  // on_roundabout the mean (2); a vehicle on the branch (35 m) counts in neither
  auto obs = feed(20, 5.0, [](int k) {
    std::vector<MacroVehicle> v{polar(0, 25.0, 0.1, 1.0), polar(9, 35.0, 0.1, 1.0)};
    if (k % 10 >= 5) {
      v.push_back(polar(1, 25.0, 1.0, 1.0));
      v.push_back(polar(2, 25.0, 2.0, 1.0));
    }
    return v;
  });
  ASSERT_EQ(obs.samples().size(), 2U);
  for (const MacroSample& s : obs.samples()) {
    EXPECT_EQ(s.on_ring_start, 1);
    EXPECT_DOUBLE_EQ(s.on_ring, 2.0);
  }
}

TEST(MacroObserver, CrossingOnTheRingEdgesAndExactlyOnTheLine) {
  // the reference point moves along the 45 deg detector's normal at radius 20 (the inner edge)
  const double psi = 0.25 * kPi;
  const double ux = std::cos(psi), uy = std::sin(psi);
  auto at = [&](double r, double s) {
    return MacroVehicle{0, r * ux - s * uy, r * uy + s * ux, 1.0};
  };
  // lands exactly on the line in frame 1, leaves in frame 2: one crossing, not two
  auto obs = feed(3, 10.0, [&](int k) { return std::vector<MacroVehicle>{at(20.0, -1.0 + k)}; });
  EXPECT_EQ(obs.samples()[0].crossings[0], 1);
  auto outside =
      feed(3, 10.0, [&](int k) { return std::vector<MacroVehicle>{at(30.5, -1.0 + k)}; });
  EXPECT_EQ(outside.samples()[0].crossings[0], 0);
}

TEST(MacroObserver, TimeAveragesExitsReleasesAndThePartialLastSample) {
  // vehicle 0 on the ring for frames 0-9, vehicle 1 on a branch for frames 0-14 and on
  // the ring for 15-24; 4 s samples (8 frames), 25 frames: samples of 8, 8, 8, 1 steps
  MacroObserver obs(layout(), 4.0, kDt, 4);
  for (int k = 0; k < 25; ++k) {
    std::vector<MacroVehicle> vs;
    if (k < 10) vs.push_back(polar(0, 25.0, 0.001 * k, 2.0));
    vs.push_back(k < 15 ? polar(1, 40.0, 0.0, 1.0) : polar(1, 29.0, 0.001 * k, 4.0));
    const std::vector<int> q = {k < 4 ? 2 : 0, k == 9 ? 3 : 0, 0, 0};
    MacroFrame f;
    f.t = k * kDt;
    f.vehicles = vs;
    f.queues = q;
    f.released = k == 0 ? 3 : (k == 17 ? 1 : 0);
    f.exited = k == 9 ? 1 : 0;  // vehicle 0 leaves at the end of frame 9's step
    obs.observe(f);
  }
  const std::vector<MacroVehicle> end = {polar(1, 29.0, 0.025, 4.0)};
  obs.finish(12.5, end);
  const auto& s = obs.samples();
  ASSERT_EQ(s.size(), 4U);
  EXPECT_DOUBLE_EQ(s[0].t_start, 0.0);
  EXPECT_DOUBLE_EQ(s[0].t_end, 4.0);
  EXPECT_DOUBLE_EQ(s[0].on_ring, 1.0);  // vehicle 0 all 8 steps
  EXPECT_DOUBLE_EQ(s[0].on_network, 2.0);
  EXPECT_DOUBLE_EQ(s[1].on_ring, 3.0 / 8.0);  // vehicle 0 in frames 8, 9, vehicle 1 in frame 15
  EXPECT_DOUBLE_EQ(s[2].on_ring, 8.0 / 8.0);  // vehicle 1, frames 16-23 (15 belongs to sample 1)
  EXPECT_DOUBLE_EQ(s[0].mean_speed(), 2.0);
  EXPECT_DOUBLE_EQ(s[1].mean_speed(), (2.0 * 2.0 + 4.0 * 1.0) / 3.0);  // frames 8, 9 and 15
  EXPECT_EQ(s[0].exited, 0);
  EXPECT_EQ(s[1].exited, 1);
  EXPECT_EQ(s[0].released, 3);
  EXPECT_EQ(s[2].released, 1);
  EXPECT_EQ(s[0].entered, 1);  // vehicle 0 appeared on the ring
  EXPECT_EQ(s[1].entered, 1);  // vehicle 1 moved onto the ring in the step from frame 14 to 15
  EXPECT_EQ(s[2].entered, 0);
  EXPECT_EQ(s[0].max_queue[0], 2);
  EXPECT_EQ(s[0].queued, 0);  // at the sample's last step
  EXPECT_EQ(s[1].max_queue[1], 3);
  EXPECT_EQ(s[1].max_queue_any(), 3);
  // the partial last sample: one step, flow per hour of its own length
  EXPECT_EQ(s[3].steps, 1);
  EXPECT_DOUBLE_EQ(s[3].t_start, 12.0);
  EXPECT_DOUBLE_EQ(s[3].t_end, 12.5);
  EXPECT_DOUBLE_EQ(s[3].length(), 0.5);
  // no vehicle on the ring: the mean speed is undefined, not 0
  MacroObserver empty(layout(), 4.0, kDt, 4);
  const std::vector<MacroVehicle> branch = {polar(0, 40.0, 0.0, 3.0)};
  MacroFrame f;
  f.vehicles = branch;
  empty.observe(f);
  empty.finish(kDt, branch);
  EXPECT_TRUE(std::isnan(empty.samples()[0].mean_speed()));
}

TEST(MacroObserver, PartialSampleFlowUsesItsOwnLength) {
  // one vehicle crosses the 45 deg detector in the last, 1 s long sample of a 3 s run
  const double psi = 0.25 * kPi;
  auto obs = feed(6, 2.0, [&](int k) {
    return std::vector<MacroVehicle>{polar(0, 25.0, psi - 0.05 + (k >= 5 ? 0.1 : 0.0), 1.0)};
  });
  const auto& s = obs.samples();
  ASSERT_EQ(s.size(), 2U);
  EXPECT_EQ(s[0].crossings[0], 0);
  // the step from frame 4 (t = 2) to frame 5 belongs to the second sample
  EXPECT_EQ(s[1].crossings[0], 1);
  EXPECT_DOUBLE_EQ(s[1].length(), 1.0);
  EXPECT_DOUBLE_EQ(s[1].flow_vph(), (1.0 / 4.0) * 3600.0 / 1.0);
}

TEST(MacroObserver, LastStepCountsThroughFinish) {
  const double psi = 0.25 * kPi;
  MacroObserver obs(layout(), 10.0, kDt, 4);
  const std::vector<MacroVehicle> before = {polar(0, 25.0, psi - 0.01, 1.0)};
  const std::vector<MacroVehicle> after = {polar(0, 25.0, psi + 0.01, 1.0)};
  MacroFrame f;
  f.vehicles = before;
  obs.observe(f);
  EXPECT_EQ(obs.samples()[0].crossings[0], 0);
  obs.finish(kDt, after);
  EXPECT_EQ(obs.samples()[0].crossings[0], 1);
}

TEST(MacroCsv, HeaderAndFormat) {
  auto obs =
      feed(4, 1.0, [](int k) { return std::vector<MacroVehicle>{polar(3, 25.0, 0.1 * k, 2.5)}; });
  const std::string csv = macro_csv(obs.samples(), 4, 4);
  std::istringstream in(csv);
  std::string header, row1, row2, extra;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("t_start,t_end,on_roundabout,exited,mean_speed,flow_vph,entered,released,"
                         "queued,max_queue,"
                         "on_network,on_roundabout_start,det_0,det_1,det_2,det_3,max_queue_0,",
                         0),
            0U)
      << header;
  std::getline(in, row1);
  std::getline(in, row2);
  EXPECT_FALSE(std::getline(in, extra));
  EXPECT_EQ(row1.rfind("0.000,1.000,1.000,0,2.500,", 0), 0U) << row1;
  EXPECT_EQ(row2.rfind("1.000,2.000,", 0), 0U) << row2;
  // an empty ring leaves mean_speed empty
  MacroSample s;
  s.t_end = 1.0;
  s.crossings.assign(1, 0);
  s.max_queue.assign(1, 0);
  const std::string one = macro_csv({s}, 1, 1);
  EXPECT_NE(one.find("\n0.000,1.000,0.000,0,,0.000,"), std::string::npos) << one;
}

}  // namespace
}  // namespace lanefree
