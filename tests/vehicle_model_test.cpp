// step_exact against a fine numerical integration of (1), plus the delta -> 0
// limit and the stop-inside-a-step rule of decisions.md D1.
#include "lanefree/vehicle_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "lanefree/math.hpp"

namespace lanefree {
namespace {

constexpr double kWheelbase = 4.2;

// reference state in extended precision, so that 20000 rk4 substeps do not
// pile up double rounding error larger than the error being measured
struct RefState {
  long double x, y, theta, v;
};

// right-hand side of (1)
RefState rhs(const RefState& s, long double k) {
  return {s.v * std::cos(s.theta), s.v * std::sin(s.theta), s.v * k, 0.0L};
}

RefState axpy(const RefState& s, long double h, const RefState& d) {
  return {s.x + h * d.x, s.y + h * d.y, s.theta + h * d.theta, s.v + h * d.v};
}

// classic rk4 on (1); only used where speed stays non-negative over the step
VehicleState rk4(const VehicleState& s0, Control c, double wheelbase, double dt, int n) {
  const long double k = std::tan(static_cast<long double>(c.delta)) / wheelbase;
  const long double F = c.F;
  const long double h = static_cast<long double>(dt) / n;
  RefState s{s0.x, s0.y, s0.theta, s0.v};
  for (int i = 0; i < n; ++i) {
    // v is linear in time: the speed slope F enters through the v of each stage
    RefState k1 = rhs(s, k);
    RefState s2 = axpy(s, 0.5L * h, k1);
    s2.v = s.v + 0.5L * h * F;
    RefState k2 = rhs(s2, k);
    RefState s3 = axpy(s, 0.5L * h, k2);
    s3.v = s2.v;
    RefState k3 = rhs(s3, k);
    RefState s4 = axpy(s, h, k3);
    s4.v = s.v + h * F;
    RefState k4 = rhs(s4, k);
    s.x += h / 6.0L * (k1.x + 2.0L * k2.x + 2.0L * k3.x + k4.x);
    s.y += h / 6.0L * (k1.y + 2.0L * k2.y + 2.0L * k3.y + k4.y);
    s.theta += h / 6.0L * (k1.theta + 2.0L * k2.theta + 2.0L * k3.theta + k4.theta);
    s.v = static_cast<long double>(s0.v) + F * h * (i + 1);  // exact ramp, no drift
  }
  return {static_cast<double>(s.x), static_cast<double>(s.y), static_cast<double>(s.theta),
          static_cast<double>(s.v)};
}

double pos_err(const VehicleState& a, const VehicleState& b) {
  return std::hypot(a.x - b.x, a.y - b.y);
}

TEST(VehicleModel, MatchesFineIntegrationOfBicycleModel) {
  const double deltas[] = {0.0, 1e-8, 0.3, -0.3};
  const double forces[] = {-4.0, 0.0, 0.6};
  const double thetas[] = {0.0, 0.7, -2.0, kPi / 2.0};
  const double dts[] = {0.1, 1.0};
  double max_pos = 0.0;
  double max_theta = 0.0;
  double max_v = 0.0;
  for (double dt : dts) {
    for (double delta : deltas) {
      for (double F : forces) {
        for (double th : thetas) {
          const VehicleState s0{3.0, -2.0, th, 12.0};
          StepInfo info;
          info.stopped_in_step = true;  // must be cleared
          const VehicleState got = step_exact(s0, {F, delta}, kWheelbase, dt, &info);
          const VehicleState ref = rk4(s0, {F, delta}, kWheelbase, dt, 20000);
          EXPECT_FALSE(info.stopped_in_step);
          const double ep = pos_err(got, ref);
          EXPECT_LE(ep, 1e-9) << "dt=" << dt << " delta=" << delta << " F=" << F << " th=" << th;
          EXPECT_NEAR(got.theta, ref.theta, 1e-10);
          EXPECT_NEAR(got.v, ref.v, 1e-12);
          max_pos = std::max(max_pos, ep);
          max_theta = std::max(max_theta, std::abs(got.theta - ref.theta));
          max_v = std::max(max_v, std::abs(got.v - ref.v));
        }
      }
    }
  }
  std::printf("[ info ] max |dpos| %.3g m, |dtheta| %.3g rad, |dv| %.3g m/s vs rk4(20000)\n",
              max_pos, max_theta, max_v);
}

TEST(VehicleModel, ExactAcrossTaylorThreshold) {
  // sinc switches to its series at |k ell / 2| = 1e-2; sweep steering angles
  // that put the half-angle on both sides of it (ell ~ 1.2 m at dt = 0.1)
  const VehicleState s0{0.0, 0.0, 0.4, 12.0};
  const double dt = 0.1;
  const double ell = 12.0 * dt + 0.5 * 0.6 * dt * dt;
  const double delta_at = steering_from_curvature(2.0 * 1e-2 / ell, kWheelbase);
  double max_pos = 0.0;
  for (int i = -20; i <= 20; ++i) {
    const double delta = delta_at * (1.0 + 1e-3 * i);
    const VehicleState got = step_exact(s0, {0.6, delta}, kWheelbase, dt);
    const VehicleState ref = rk4(s0, {0.6, delta}, kWheelbase, dt, 20000);
    max_pos = std::max(max_pos, pos_err(got, ref));
    EXPECT_LE(pos_err(got, ref), 1e-9) << delta;
  }
  // the two sides of the switch agree as the exact model does: nearly equal
  // steering gives nearly equal states (no jump at the threshold)
  const double eps = 1e-12;
  const VehicleState lo = step_exact(s0, {0.6, delta_at * (1.0 - eps)}, kWheelbase, dt);
  const VehicleState hi = step_exact(s0, {0.6, delta_at * (1.0 + eps)}, kWheelbase, dt);
  EXPECT_LE(pos_err(lo, hi), 1e-13);
  std::printf("[ info ] max |dpos| across series threshold %.3g m\n", max_pos);
}

TEST(VehicleModel, StraightLimitIsExactHalfFTSquared) {
  const double v = 12.0;
  const double F = 0.6;
  for (double dt : {0.1, 1.0}) {
    for (double th : {0.0, 0.9, -2.5}) {
      const VehicleState s0{1.0, 2.0, th, v};
      const VehicleState got = step_exact(s0, {F, 0.0}, kWheelbase, dt);
      const double d = v * dt + 0.5 * F * dt * dt;
      EXPECT_NEAR(got.x, 1.0 + d * std::cos(th), 1e-13);
      EXPECT_NEAR(got.y, 2.0 + d * std::sin(th), 1e-13);
      EXPECT_EQ(got.theta, th);
      EXPECT_NEAR(got.v, v + F * dt, 1e-14);
      // the authors' simulator branch (D1) would travel v T + F T^2
      const double wrong = v * dt + F * dt * dt;
      const VehicleState bad{1.0 + wrong * std::cos(th), 2.0 + wrong * std::sin(th), th, 0.0};
      EXPECT_NEAR(pos_err(got, bad), 0.5 * F * dt * dt, 1e-12);
      EXPECT_GT(pos_err(got, bad), 1e-3);
    }
  }
}

TEST(VehicleModel, ContinuousAtZeroSteering) {
  for (double F : {-4.0, 0.0, 0.6}) {
    for (double th : {0.0, 1.0, -2.0}) {
      const VehicleState s0{5.0, -7.0, th, 12.0};
      const VehicleState a = step_exact(s0, {F, 1e-12}, kWheelbase, 0.1);
      const VehicleState b = step_exact(s0, {F, 0.0}, kWheelbase, 0.1);
      const VehicleState c = step_exact(s0, {F, -1e-12}, kWheelbase, 0.1);
      EXPECT_NEAR(a.x, b.x, 1e-12);
      EXPECT_NEAR(a.y, b.y, 1e-12);
      EXPECT_NEAR(a.theta, b.theta, 1e-12);
      EXPECT_NEAR(c.x, b.x, 1e-12);
      EXPECT_NEAR(c.y, b.y, 1e-12);
      EXPECT_NEAR(c.theta, b.theta, 1e-12);
      EXPECT_EQ(a.v, b.v);
    }
  }
}

TEST(VehicleModel, StopsInsideStepWithoutReversing) {
  const double v = 0.2;
  const double F = -4.0;
  for (double delta : {0.0, 0.3}) {
    const VehicleState s0{1.0, 1.0, 0.5, v};
    StepInfo info;
    const VehicleState got = step_exact(s0, {F, delta}, kWheelbase, 0.1, &info);
    EXPECT_TRUE(info.stopped_in_step);
    EXPECT_EQ(got.v, 0.0);
    const double ell = v * v / (2.0 * 4.0);  // 5 mm, reached at t = 0.05 s
    // arc length: heading turns by k ell, chord of that arc
    const double k = curvature_from_steering(delta, kWheelbase);
    EXPECT_NEAR(got.theta - s0.theta, k * ell, 1e-15);
    // the same motion integrated only up to t_stop
    const VehicleState ref = rk4(s0, {F, delta}, kWheelbase, v / 4.0, 20000);
    EXPECT_LE(pos_err(got, ref), 1e-12);
    if (delta == 0.0) {
      EXPECT_NEAR(pos_err(got, s0), ell, 1e-15);
    }
    // never travels backwards: the wrong unclamped step would go to v T + F T^2/2 < 0
    EXPECT_GT(dot(Vec2{got.x - s0.x, got.y - s0.y}, unit(s0.theta)), 0.0);
  }
}

TEST(VehicleModel, ExactStopAtEndOfStepIsNotFlagged) {
  StepInfo info;
  const VehicleState got = step_exact({0.0, 0.0, 0.0, 0.4}, {-4.0, 0.0}, kWheelbase, 0.1, &info);
  EXPECT_FALSE(info.stopped_in_step);
  EXPECT_NEAR(got.v, 0.0, 1e-15);
  EXPECT_GE(got.v, 0.0);
  EXPECT_NEAR(got.x, 0.02, 1e-15);
}

TEST(VehicleModel, ZeroSpeedStaysPut) {
  for (double F : {0.0, -4.0}) {
    for (double delta : {0.0, 0.4, -0.4}) {
      const VehicleState s0{2.0, 3.0, 1.2, 0.0};
      const VehicleState got = step_exact(s0, {F, delta}, kWheelbase, 0.1);
      EXPECT_EQ(got.x, s0.x);
      EXPECT_EQ(got.y, s0.y);
      EXPECT_EQ(got.theta, s0.theta);
      EXPECT_EQ(got.v, 0.0);
    }
  }
}

#ifndef NDEBUG
TEST(VehicleModelDeathTest, NegativeSpeedIsAProgrammingError) {
  EXPECT_DEATH(step_exact({0.0, 0.0, 0.0, -0.1}, {0.0, 0.0}, kWheelbase, 0.1), "negative speed");
}
#endif

TEST(VehicleModel, SteeringCurvatureYawRate) {
  for (double delta : {-0.8, -0.3, 0.0, 1e-9, 0.3, 0.8}) {
    const double c = curvature_from_steering(delta, kWheelbase);
    EXPECT_NEAR(c, std::tan(delta) / kWheelbase, 1e-15);
    EXPECT_NEAR(steering_from_curvature(c, kWheelbase), delta, 1e-15);
    // (2) u = v tan(delta) / sigma = v * curvature
    EXPECT_NEAR(yaw_rate(12.0, delta, kWheelbase), 12.0 * c, 1e-14);
  }
  EXPECT_EQ(yaw_rate(0.0, 0.5, kWheelbase), 0.0);
  // a circle of radius r needs atan(sigma / r), cf. (30)
  EXPECT_NEAR(steering_from_curvature(1.0 / 50.0, kWheelbase), std::atan(kWheelbase / 50.0),
              1e-15);
}

// step_exact_curvature with tan(delta) / sigma is step_exact, bit for bit
TEST(VehicleModel, StepWithTheCurvatureGivenIsTheSameStep) {
  const double sigma = 4.2;
  int stopped = 0;
  for (double v : {0.0, 0.3, 5.0, 14.0})
    for (double F : {-6.0, -1.0, 0.0, 2.0})
      for (double delta : {-0.6, -0.01, 0.0, 0.2, 0.6}) {
        const VehicleState s{3.0, -40.0, 1.3, v};
        StepInfo a, b;
        const VehicleState x = step_exact(s, {F, delta}, sigma, 0.1, &a);
        const VehicleState y =
            step_exact_curvature(s, F, curvature_from_steering(delta, sigma), 0.1, &b);
        EXPECT_EQ(x.x, y.x);
        EXPECT_EQ(x.y, y.y);
        EXPECT_EQ(x.theta, y.theta);
        EXPECT_EQ(x.v, y.v);
        EXPECT_EQ(a.stopped_in_step, b.stopped_in_step);
        stopped += a.stopped_in_step;
      }
  EXPECT_GT(stopped, 0);
}

}  // namespace
}  // namespace lanefree
