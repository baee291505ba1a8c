// Macroscopic measurement of a run (paper Section VI.C; docs/decisions.md D31):
// fixed-length samples of the vehicles on the ring, their mean speed, the exits,
// and the flow over detectors between consecutive branches. A pure observer: it
// is fed one frame per step and never looks into the simulation.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "lanefree/math.hpp"

namespace lanefree {

// What the observer sees of one vehicle: its reference point and speed.
struct MacroVehicle {
  int id = 0;
  double x = 0.0, y = 0.0;  // m, reference point (rear-axle midpoint)
  double v = 0.0;           // m/s
};

// One step [t, t + dt) of the run.
struct MacroFrame {
  double t = 0.0;                          // s, start of the step
  std::span<const MacroVehicle> vehicles;  // on the road at t (the step's trajectory rows)
  std::span<const int> queues;  // per entrance, vehicles waiting at t (after the release stage)
  int released = 0;             // demand vehicles whose release time came at t (joined a queue)
  int exited = 0;               // vehicles that left the network at the end of the step
};

// Where the measurement is taken.
struct MacroLayout {
  double inner_radius = 0.0;  // m: "on the ring" is inner_radius <= |p| <= outer_radius
  double outer_radius = 0.0;
  std::vector<double> detector_angles;  // rad, one radial detector from R_in to R_out each
};

// Detectors at the angular midpoints between consecutive branch axes (in
// counter-clockwise order): detector k lies counter-clockwise of branch k, halfway
// to the next branch axis. One branch: the detector is opposite it.
std::vector<double> detector_angles(std::span<const double> branch_angles_rad);

// One sample; every step belongs to the sample that holds its start time.
struct MacroSample {
  double t_start = 0.0;     // s
  double t_end = 0.0;       // s, end of the sample's last step (shorter for a partial last sample)
  std::int64_t steps = 0;   // steps in the sample
  double on_ring = 0.0;     // vehicles on the ring, averaged over the steps
  double on_network = 0.0;  // vehicles on the road (ring and branches), averaged over the steps
  // vehicles on the ring at the sample's first step: unlike on_ring, not moved by the
  // sample's own exits and entries (decisions.md D31)
  std::int64_t on_ring_start = 0;
  double speed_sum = 0.0;  // m/s, sum of v over ring vehicle-steps
  std::int64_t ring_vehicle_steps = 0;
  std::int64_t exited = 0;    // vehicles out of the network during the sample
  std::int64_t entered = 0;   // vehicles whose reference point reached the ring for the first time
  std::int64_t released = 0;  // demand releases in the sample
  std::int64_t queued = 0;    // vehicles waiting at all entrances at the sample's last step
  std::vector<std::int64_t> crossings;  // per detector, counter-clockwise crossings
  std::vector<int> max_queue;           // per entrance, longest queue seen in the sample

  double length() const { return t_end - t_start; }
  // m/s over ring vehicle-steps; NaN when no vehicle was on the ring
  double mean_speed() const;
  // veh/h: mean over the detectors of their counts, per hour of sample
  double flow_vph() const;
  int max_queue_any() const;
};

class MacroObserver {
 public:
  // interval: sample length in s, a whole number of steps of dt
  MacroObserver(MacroLayout layout, double interval, double dt, std::size_t entrances);

  void observe(const MacroFrame& frame);
  // the positions after the last step (for its detector crossings and ring entries);
  // closes the last, possibly partial, sample at t_end
  void finish(double t_end, std::span<const MacroVehicle> vehicles);

  const std::vector<MacroSample>& samples() const { return samples_; }
  const MacroLayout& layout() const { return layout_; }

 private:
  struct Track {
    double x = 0.0, y = 0.0;
    std::int64_t frame = -1;  // last frame the vehicle was seen in
    bool entered = false;
  };
  bool on_ring(double x, double y) const;
  // the step from the vehicle's last seen position to (x, y), counted in `into`
  void move(Track& tr, double x, double y, MacroSample& into);
  void open_sample(double t);

  MacroLayout layout_;
  std::vector<Vec2> detector_units_;  // unit(detector angle), once
  std::int64_t steps_per_sample_;
  double dt_;
  std::size_t entrances_;
  std::vector<MacroSample> samples_;
  std::vector<Track> tracks_;  // by vehicle id
  std::int64_t frame_ = 0;     // frames observed
  bool finished_ = false;
};

// macro.csv: header and one line per sample (columns in docs/outputs.md)
std::string macro_csv(const std::vector<MacroSample>& samples, std::size_t detectors,
                      std::size_t entrances);

}  // namespace lanefree
