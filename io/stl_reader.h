#pragma once
// Reading STL surface meshes (ASCII or binary) into a TriangleMesh.
//
// Units: a file coordinate u becomes scale * metres_per_unit * u metres. The
// frame is the file's; LoadStlMeniscus() re-expresses the mesh in frame M.
#include <stdexcept>
#include <string>

#include "engine/mesh.h"
#include "fixtures/specimen.h"

namespace tessera {

// Reads an STL file as a triangle soup: every facet gets its own three
// vertices, in file order (weld with WeldVertices(), mesh_repair.h). Facet
// normals in the file are ignored; the vertex order is kept.
//
// Format detection: a file of exactly 84 + 50 n bytes, n the little-endian
// uint32 at byte 80, is binary (even if its header starts with "solid");
// otherwise a file that starts with "solid" is parsed as ASCII
//   solid [name]
//     facet normal nx ny nz / outer loop / vertex x y z (3 times) /
//     endloop / endfacet   (repeated)
//   endsolid [name]
// Keywords are case-insensitive and whitespace is free within a line.
// @throws StlFileError naming the file if it cannot be read, is neither
// format, or (ASCII) is malformed, with the line number of the fault (facets
// with other than 3 vertices included): bad input, as a bad YAML file is.
// @throws std::invalid_argument if metres_per_unit or scale is not > 0.
TriangleMesh ReadStl(const std::string& path, double metres_per_unit, double scale);

// A geometry file that cannot be used (unreadable, not an STL, malformed,
// open after repair). An std::invalid_argument: the user's input is at fault
// (the command line's exit 2).
class StlFileError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Loads a specimen's STL mesh in frame M:
//   1. ReadStl(path, metres_per_unit, scale);
//   2. WeldVertices() at 1e-7 of the bounding-box diagonal (STL repeats each
//      vertex per facet, bit for bit in binary files and to the printed digits
//      in ASCII ones);
//   3. CloseHoles();
//   4. p_M = rotation * p + translation (TransformMesh());
//   5. OrientOutward() (after the transform, which may be a reflection);
//   6. if center_on_com, translate in x and y so that the centre of mass of
//      the (uniform) solid is on the z axis of M.
// @throws StlFileError as ReadStl, or if the mesh is still open after
// CloseHoles().
// @throws std::invalid_argument if `rotation` is not orthogonal (|R^T R - 1|
// > 1e-9) or as ReadStl.
TriangleMesh LoadStlMeniscus(const StlMeniscus& stl);

}  // namespace tessera
