// Immutable roundabout geometry: ring, branches, coordinate transforms and the
// exact body-on-road test (Sections II.B-C, IV.A).
//
// Conventions (right-hand traffic, counter-clockwise circulation): a branch with
// axis a = (cos phi, sin phi) and left normal n = (-sin phi, cos phi) has its
// entry half on the counter-clockwise side (0 <= p.n <= entry_width) and its
// exit half on the clockwise side (-exit_width <= p.n <= 0).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lanefree/math.hpp"
#include "lanefree/params.hpp"

namespace lanefree {

struct Branch {
  std::string name;
  double angle = 0.0;  // rad, axis angle
  Vec2 a;              // axis direction (outbound)
  Vec2 n;              // left normal of the axis
  double entry_width = 0.0;
  double exit_width = 0.0;
  double length = 0.0;       // m beyond the outer circle
  double end_along = 0.0;    // m, p.a of the branch end line (outer_radius + length)
  double entry_corner = 0.0; // rad, polar angle of the entry half's outer corner on the outer circle
  double exit_corner = 0.0;  // rad, polar angle of the exit half's outer corner on the outer circle
  double exit_point = 0.0;   // rad, polar angle of the exit half's centre on the outer circle (aim point)

  double along(Vec2 p) const { return dot(p, a); }
  double lateral(Vec2 p) const { return dot(p, n); }
  // p in the branch's strip: ahead of the centre, between the two sides (with
  // `margin` > 0: at least that far inside each of the three)
  bool strip_holds(Vec2 p, double margin = 0.0) const {
    const double lat = lateral(p);
    return along(p) > margin && lat >= -exit_width + margin && lat <= entry_width - margin;
  }
};

// (4) polar coordinates of a pose; s is the deviation from the circular angle
struct Polar {
  double r = 0.0;
  double phi = 0.0;
  double s = 0.0;
};
Polar to_polar(double x, double y, double theta);

// (6) skewed coordinates for a path of angle theta_p; xi = theta - theta_p (7)
struct Skewed {
  double x = 0.0;
  double y = 0.0;
  double xi = 0.0;
};
Skewed to_skewed(double x, double y, double theta, double theta_p);
Vec2 from_skewed(double xs, double ys, double theta_p);

class Roundabout {
 public:
  explicit Roundabout(const GeometryDef& def);

  double inner_radius() const { return r_in_; }
  double outer_radius() const { return r_out_; }
  int branch_count() const { return static_cast<int>(branches_.size()); }
  const Branch& branch(int k) const { return branches_[static_cast<size_t>(k)]; }
  const std::vector<Branch>& branches() const { return branches_; }

  // Branch whose strip (outside the outer circle) contains p, or -1.
  int branch_at(Vec2 p) const;
  // Point on the drivable area: ring or a branch strip (strips are open at their far end).
  bool on_road(Vec2 p) const;
  // The branches whose strip may hold a point of the convex polygon `poly`: a bit
  // per branch, clear where every corner lies beyond one of the strip's edges
  // (the line through the centre or a side) by more than `margin`; all bits set
  // with more than 64 branches.
  std::uint64_t branches_meeting(const Vec2* poly, int n, double margin) const;
  // on_road(p) with only the branches of `mask` tried off the ring: the same
  // answer for every p of the polygon behind the mask (within its margin)
  bool on_road_among(Vec2 p, std::uint64_t mask) const {
    const double r2 = dot(p, p);
    if (r2 < r_in_ * r_in_) return false;
    if (r2 <= r_out_ * r_out_) return true;
    return in_strip_among(p, mask);
  }
  // Exact test that the whole body lies on the drivable area, the body shrunk by
  // `tolerance` on every side first (tolerance = 0: exact).
  bool body_on_road(const Body& b, double tolerance = 0.0) const;
  // How far the body reaches off the road (m, 0 when on it): the largest
  // distance of a body point from the drivable area, measured against the island
  // and against each gap between branches.
  double body_offroad_depth(const Body& b) const;

 private:
  // p (outside the outer circle) in the strip of a branch of `mask`
  bool in_strip_among(Vec2 p, std::uint64_t mask) const;
  // A convex piece of the area outside the outer circle that is not road: the gap
  // between two branch mouths is split into pieces, each the intersection of two
  // half-planes {q : dot(q, n_i) >= c_i} (outside the circle is tested separately).
  struct GapPiece {
    Vec2 n1;
    double c1;
    Vec2 n2;
    double c2;
    bool edge1;  // half-plane 1 is a branch edge (distance to it is distance to road)
    bool edge2;
  };
  double r_in_;
  double r_out_;
  std::vector<Branch> branches_;  // in scenario order
  std::vector<GapPiece> gaps_;
};

// Sutherland-Hodgman clip of a convex polygon by the half-plane {q : dot(q, nrm) >= c};
// `out` needs room for n + 1 vertices. Returns the vertex count.
int clip_convex(const Vec2* in, int n, Vec2 nrm, double c, Vec2* out);

// Distance from point q to a convex polygon (0 when q is inside).
double point_polygon_distance(Vec2 q, const Vec2* poly, int n);

// How far a body reaches across the median of `branch` into the other half, on the
// branch (only its corners beyond the outer circle count): from the entry half
// into the exit half when `entering`, else from the exit half into the entry half (m).
double median_depth(const Roundabout& g, int branch, bool entering, const Body& body);

}  // namespace lanefree
