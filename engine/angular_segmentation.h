#pragma once
// Angular segmentation of a meniscus surface mesh into wedge cells, as the
// thesis's Macro_div2: the solid is intersected with cylinder sectors of angle
// `cell_angle` about the vertical axis (+z of frame M) through the centre C,
// p_MoC_M = (COM_x, COM_y, COM_z) + (center_offset, 0). Cells that hold no
// material are dropped; the rest are numbered in order of increasing angle
// (from the start angle about +z), so cells 0 and N-1 are the horns.
//
// Mass properties are exact for the polyhedron: volume integrals are turned
// into surface integrals with fields F = (x, y, 0) g / (deg_xy(g) + 2) about
// C, whose flux through the radial cut planes is zero, so the cut faces need
// not be built. Open meshes (not watertight) must be closed first with
// CloseHoles() (mesh_repair.h).
#include <limits>
#include <vector>

#include <Eigen/Dense>

#include "engine/mesh.h"

namespace tessera {

// A point sampled on a cell's outer surface, in frame M.
struct SurfaceSample {
  Eigen::Vector3d p_MoP_M;      // m
  Eigen::Vector3d normal_M;     // unit, outward
  double area = 0.0;            // m^2 represented by this sample
};

struct SegmentCell {
  int index = 0;
  double angle_begin = 0.0;     // rad about +z through C, from +x
  double angle_end = 0.0;       // rad
  MassProperties mass;          // in frame M
  std::vector<SurfaceSample> surface;  // outer surface only (not the cut faces)
  TriangleMesh mesh;            // outer surface clipped to the cell (for export)
};

struct AngularSegmentationOptions {
  // Ranges (SegmentAngularly throws std::invalid_argument outside them).
  double cell_angle = 0.20943951023931956;               // rad (12 deg), in (0, pi]
  Eigen::Vector2d center_offset = Eigen::Vector2d(0.0, -2.0e-3);  // m, finite
  // First cut angle; when NaN the cuts are symmetric about the mean direction
  // of the material seen from C (so both horns get equal cells).
  double start_angle = std::numeric_limits<double>::quiet_NaN();  // rad, finite or NaN
  double density = 1100.0;                               // kg/m^3, > 0
  // Target spacing of surface samples; each triangle clipped to the cell is
  // subdivided until its edges are shorter than this.
  double sample_spacing = 0.4e-3;                        // m, > 0
  // Cells with less than this fraction of the total volume are dropped
  // (slivers at the horns).
  double min_volume_fraction = 1e-3;                     // dimensionless, in [0, 1)
};

struct AngularSegmentation {
  Eigen::Vector3d p_MoC_M = Eigen::Vector3d::Zero();  // segmentation centre, m
  MassProperties whole;                               // of the whole mesh, frame M
  std::vector<SegmentCell> cells;
};

// Mass properties of a closed, outward-oriented triangle mesh (divergence theorem).
MassProperties ComputeMassProperties(const TriangleMesh& mesh, double density);

// Segments `mesh` (closed, outward-oriented, in frame M, metres).
// @throws std::invalid_argument if options are out of range or the mesh is empty.
AngularSegmentation SegmentAngularly(const TriangleMesh& mesh,
                                     const AngularSegmentationOptions& options);

}  // namespace tessera
