#pragma once
// Triangle surface meshes and their mass properties.
//
// Frames and units: vertices are points in metres, in whatever frame the
// producer states: the STL reader, the file's frame after unit and scale;
// the parametric meniscus, the specimen frame M (docs/notation.md). The
// names below write that frame as W (p_WoV_W).
#include <array>
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace tessera {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;       // m
  std::vector<std::array<int, 3>> triangles;   // counter-clockwise seen from outside
};

// Mass properties of a uniform-density solid, about its centre of mass Scm,
// expressed in the mesh's frame.
struct MassProperties {
  double volume = 0.0;                        // m^3
  double mass = 0.0;                          // kg
  Eigen::Vector3d p_center_of_mass = Eigen::Vector3d::Zero();  // m
  Eigen::Matrix3d inertia_about_com = Eigen::Matrix3d::Zero();  // kg*m^2
};

// An edge of a triangle, directed as the triangle traverses it: the triangle
// (a, b, c) has the directed edges a->b, b->c and c->a.
struct DirectedEdge {
  int from = 0;
  int to = 0;
};

// The closed, outward-oriented box [p_min, p_max] (m): 8 vertices, 12 triangles.
TriangleMesh MakeBoxMesh(const Eigen::Vector3d& p_min, const Eigen::Vector3d& p_max);

// Signed volume enclosed by a closed mesh, sum over triangles of
// p_a . (p_b x p_c) / 6 (m^3): positive when the triangles are counter-clockwise
// seen from outside, negative when they all face inwards.
double SignedVolume(const TriangleMesh& mesh);

// The edges used by exactly one triangle (the rims of holes), directed as their
// triangle traverses them. Edges used by three or more triangles (non-manifold)
// are not boundary edges. Vertices are compared by index, not position (weld
// first, see mesh_repair.h).
std::vector<DirectedEdge> FindBoundaryEdges(const TriangleMesh& mesh);

// True if every edge (by vertex index, either direction) is shared by exactly
// two triangles.
bool IsWatertight(const TriangleMesh& mesh);

// Smallest axis-aligned box holding every vertex (m); empty if there are none.
Eigen::AlignedBox3d BoundingBox(const TriangleMesh& mesh);

// Applies p <- R_BA * p + p_BoAo_B to every vertex: re-expresses a mesh given in
// frame A in frame B. Triangle order is kept, so a reflection (det R_BA < 0)
// turns the mesh inside out (see OrientOutward() in mesh_repair.h).
void TransformMesh(const Eigen::Matrix3d& R_BA, const Eigen::Vector3d& p_BoAo_B,
                   TriangleMesh* mesh);

}  // namespace tessera
