#pragma once
// The parametric meniscus (its named dimensions) and its surface mesh in the
// specimen frame M, metres.
//
// Centre-line: the ellipse c(phi) = (a cos phi, b sin phi, 0), a and b the
// semi-axes, for phi in [pi/2 - span/2, pi/2 + span/2] (the apex on +y, the
// horns towards -y). At each phi the cross-section lies in the plane spanned by
// the outward ellipse normal n(phi) ~ (b cos phi, a sin phi, 0) and +z: a
// trapezoid symmetric about z = 0 whose inner edge, at s = -w/2 along n, has
// full height h_inner and whose periphery, at s = +w/2, has full height
// h_periphery (w the radial width).
#include "engine/mesh.h"

namespace tessera {

// A wedge cross-section (thick periphery, thin inner edge, symmetric about the
// mid-plane z = 0) swept along an elliptical centre-line in the x-y plane of
// the specimen frame M. The C is centred on +y (its apex) and opens towards
// -y, where the horns are. Defaults: canine lateral (docs/vblock.md,
// "Geometry").
struct ParametricMeniscus {
  double centerline_semi_axis_x = 7.75e-3;  // m
  double centerline_semi_axis_y = 7.25e-3;  // m
  double arc_span = 4.886921905584122;      // rad (280 deg), centred on +y
  double radial_width = 4.0e-3;             // m, inner edge to periphery
  double height_periphery = 3.0e-3;         // m
  double height_inner = 0.3e-3;             // m
  int sweep_divisions = 140;                // facets along the arc
};

// Sweeps the cross-section over `sweep_divisions` equal steps of phi: 4
// vertices per station, two triangles per side face per step, and flat end
// caps of two triangles each. The result is watertight and outward oriented
// (counter-clockwise seen from outside), with 4 (N + 1) vertices and 8 N + 4
// triangles for N divisions.
// @throws std::invalid_argument if a dimension is not positive, the span is not
// in (0, 2 pi), sweep_divisions < 1, or the inner edge would cross the
// centre-line's evolute (w/2 >= the least radius of curvature, b^2/a or a^2/b).
TriangleMesh MakeParametricMeniscusMesh(const ParametricMeniscus& meniscus);

// Volume of the smooth solid (m^3), computed independently of the mesh for
// tests. The sweep's volume element is A |c'(phi)| (1 + kappa(phi) s_bar) dphi
// (Pappus's theorem along a plane curve), with A = w (h_inner + h_periphery)/2
// the cross-section area, s_bar = w (h_periphery - h_inner) / (6 (h_inner +
// h_periphery)) the offset of its area centroid along n, and kappa the
// centre-line curvature a b / |c'|^3. The phi integral is taken with
// composite Simpson's rule on 2000 intervals.
double ParametricMeniscusVolume(const ParametricMeniscus& meniscus);

}  // namespace tessera
