// STL reading (ASCII and binary, faults with line numbers) and the specimen
// loader, on small files written here and on the reference meniscus mesh.
#include "io/stl_reader.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/angular_segmentation.h"
#include "engine/mesh_repair.h"
#include "engine/units.h"

namespace tessera {
namespace {

constexpr double kRoundOffTolerance = 1e-12;
// Binary STL stores float32: about 6e-8 relative per coordinate.
constexpr double kFloatTolerance = 1e-6;

// A unit right tetrahedron, counter-clockwise from outside (file units).
const std::vector<std::array<Eigen::Vector3d, 3>>& Tetrahedron() {
  static const std::vector<std::array<Eigen::Vector3d, 3>> facets = [] {
    const Eigen::Vector3d o(0, 0, 0), x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
    return std::vector<std::array<Eigen::Vector3d, 3>>{
        {o, y, x}, {o, x, z}, {o, z, y}, {x, y, z}};
  }();
  return facets;
}

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "tessera_stl_reader_test_" + name;
}

// The files WriteFile wrote, removed when this test process's tests end.
std::vector<std::string>& WrittenFiles() {
  static std::vector<std::string> files;
  return files;
}
class WrittenFilesCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    for (const std::string& f : WrittenFiles()) std::remove(f.c_str());
  }
};
const ::testing::Environment* const kWrittenFilesCleanup =
    ::testing::AddGlobalTestEnvironment(new WrittenFilesCleanup);

std::string WriteFile(const std::string& name, const std::string& contents) {
  const std::string path = TempPath(name);
  WrittenFiles().push_back(path);
  std::ofstream(path, std::ios::binary) << contents;
  return path;
}

std::string AsciiTetrahedron() {
  std::string text = "solid tetra\n";
  for (const auto& facet : Tetrahedron()) {
    text += "  facet normal 0 0 0\n    outer loop\n";
    for (const Eigen::Vector3d& p : facet) {
      text += "      vertex " + std::to_string(p.x()) + " " + std::to_string(p.y()) + " " +
              std::to_string(p.z()) + "\n";
    }
    text += "    endloop\n  endfacet\n";
  }
  return text + "endsolid tetra\n";
}

void AppendLe(std::string* out, const void* value, std::size_t bytes) {
  out->append(static_cast<const char*>(value), bytes);  // little-endian host
}

std::string BinaryTetrahedron() {
  // An 80-byte header that starts with "solid" must not fool the detector.
  std::string data = "solid but binary";
  data.resize(80, ' ');
  const std::uint32_t count = static_cast<std::uint32_t>(Tetrahedron().size());
  AppendLe(&data, &count, 4);
  for (const auto& facet : Tetrahedron()) {
    const float normal[3] = {0.f, 0.f, 0.f};
    AppendLe(&data, normal, sizeof(normal));
    for (const Eigen::Vector3d& p : facet) {
      const float xyz[3] = {static_cast<float>(p.x()), static_cast<float>(p.y()),
                            static_cast<float>(p.z())};
      AppendLe(&data, xyz, sizeof(xyz));
    }
    const std::uint16_t attribute = 0;
    AppendLe(&data, &attribute, 2);
  }
  return data;  // 84 + 50 * 4 = 284 bytes
}

void ExpectTetrahedronSoup(const TriangleMesh& mesh, double metres_per_file_unit,
                           double tolerance) {
  ASSERT_EQ(mesh.triangles.size(), 4u);
  ASSERT_EQ(mesh.vertices.size(), 12u);  // a soup: 3 vertices per facet
  for (std::size_t f = 0; f < 4; ++f) {
    for (int v = 0; v < 3; ++v) {
      const Eigen::Vector3d expected = metres_per_file_unit * Tetrahedron()[f][v];
      EXPECT_LT((mesh.vertices[mesh.triangles[f][v]] - expected).norm(),
                tolerance * metres_per_file_unit);
    }
  }
}

// Runs `read` and returns the message of the StlFileError it throws (an
// std::invalid_argument: bad input, the command line's exit 2).
template <typename Read>
std::string RuntimeErrorMessage(Read read) {
  try {
    read();
  } catch (const StlFileError& e) {
    const std::invalid_argument& bad_input = e;
    return bad_input.what();
  }
  ADD_FAILURE() << "no StlFileError thrown";
  return {};
}

TEST(StlReaderTest, ReadsAsciiWithUnitsAndScale) {
  const std::string path = WriteFile("ascii.stl", AsciiTetrahedron());
  // File in mm, scaled by 2: 1 file unit = 2e-3 m.
  ExpectTetrahedronSoup(ReadStl(path, 1e-3, 2.0), 2e-3, kRoundOffTolerance);
}

TEST(StlReaderTest, ReadsBinaryEvenWithSolidHeader) {
  const std::string path = WriteFile("binary.stl", BinaryTetrahedron());
  ExpectTetrahedronSoup(ReadStl(path, 1.0, 1.0), 1.0, kFloatTolerance);
}

TEST(StlReaderTest, MalformedAsciiNamesFileAndLine) {
  // Line 6 is the second vertex of the first facet; it lacks z.
  const std::string text =
      "solid bad\n"
      "facet normal 0 0 1\n"
      "outer loop\n"
      "vertex 0 0 0\n"
      "\n"
      "vertex 1 0\n"
      "vertex 0 1 0\n"
      "endloop\n"
      "endfacet\n"
      "endsolid bad\n";
  const std::string path = WriteFile("bad.stl", text);
  const std::string message = RuntimeErrorMessage([&] { ReadStl(path, 1.0, 1.0); });
  EXPECT_NE(message.find(path + ":6:"), std::string::npos) << message;
}

TEST(StlReaderTest, BadNumberAndTruncationAndNonStlThrow) {
  const std::string bad_number =
      WriteFile("bad_number.stl", "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 x 0\n");
  EXPECT_NE(RuntimeErrorMessage([&] { ReadStl(bad_number, 1.0, 1.0); }).find(":4:"),
            std::string::npos);
  const std::string truncated =
      WriteFile("truncated.stl", "solid s\nfacet normal 0 0 1\nouter loop\n");
  EXPECT_NE(RuntimeErrorMessage([&] { ReadStl(truncated, 1.0, 1.0); }).find(":3:"),
            std::string::npos);
  const std::string not_stl = WriteFile("not.stl", "hello world\n");
  EXPECT_NE(RuntimeErrorMessage([&] { ReadStl(not_stl, 1.0, 1.0); }).find(not_stl),
            std::string::npos);
  const std::string missing = TempPath("does_not_exist.stl");
  EXPECT_NE(RuntimeErrorMessage([&] { ReadStl(missing, 1.0, 1.0); }).find(missing),
            std::string::npos);
  EXPECT_THROW(ReadStl(not_stl, 0.0, 1.0), std::invalid_argument);
}

TEST(StlReaderTest, LoadStlMeniscusWeldsClosesTransformsAndCentres) {
  // The tetrahedron without its facet on the plane x + y + z = 1: an open
  // three-sided corner that CloseHoles restores (the rim is one triangle, so
  // its fan is planar and the volume is exact).
  const std::string ascii = AsciiTetrahedron();
  const std::string text = ascii.substr(0, ascii.rfind("  facet normal")) + "endsolid open\n";
  StlMeniscus stl;
  stl.path = WriteFile("open.stl", text);
  stl.metres_per_unit = 1e-3;  // file in mm
  stl.scale = 3.0;             // edge 3 mm
  // A reflection (x -> -x) turns the triangles inward; the loader reorients.
  stl.rotation = Eigen::Vector3d(-1.0, 1.0, 1.0).asDiagonal();
  stl.translation = Eigen::Vector3d(5e-3, 6e-3, 7e-3);  // m
  const TriangleMesh mesh = LoadStlMeniscus(stl);
  EXPECT_TRUE(IsWatertight(mesh));
  // V = edge^3 / 6 = 4.5 mm^3, positive (outward).
  EXPECT_LT(std::abs(SignedVolume(mesh) / 4.5e-9 - 1.0), kRoundOffTolerance);
  // Centred in x and y; z keeps the translation: the COM of a corner
  // tetrahedron is at edge/4 = 0.75 mm from each face, so z = 7.75 mm.
  const Eigen::Vector3d p_MoScm_M = ComputeMassProperties(mesh, 1.0).p_center_of_mass;
  EXPECT_LT(p_MoScm_M.head<2>().norm(), kRoundOffTolerance * 1e-3);
  EXPECT_NEAR(p_MoScm_M.z(), 7.75e-3, kRoundOffTolerance * 1e-2);

  stl.rotation(0, 1) = 0.5;  // not orthogonal
  EXPECT_THROW(LoadStlMeniscus(stl), std::invalid_argument);
}

TEST(StlReaderTest, AMeshMetresAcrossOrBelowAMillimetreIsAWrongUnitOrScale) {
  // The unit tetrahedron's bounding box is 1 x 1 x 1 file units: sqrt(3)
  // units across. In mm at scale 3: 5.2 mm, fine; read as metres: 1.73 m,
  // beyond 0.5 m; in um: 1.7 um, below 1 mm. The limits themselves: scale
  // 0.5 / sqrt(3) m is 0.5 m across exactly (accepted), and a little more is not.
  StlMeniscus stl;
  stl.path = WriteFile("unit.stl", AsciiTetrahedron());
  stl.metres_per_unit = 1e-3;
  stl.scale = 3.0;
  EXPECT_NO_THROW(LoadStlMeniscus(stl));
  stl.metres_per_unit = 1.0;
  stl.scale = 1.0;
  const std::string metres = RuntimeErrorMessage([&] { LoadStlMeniscus(stl); });
  EXPECT_NE(metres.find("the mesh is 1.73 m across after unit and scale"), std::string::npos) << metres;
  stl.metres_per_unit = 1e-6;
  EXPECT_NE(RuntimeErrorMessage([&] { LoadStlMeniscus(stl); }).find("check unit and scale"), std::string::npos);
  stl.metres_per_unit = 1.0;
  stl.scale = 0.5 / std::sqrt(3.0) * (1.0 - 1e-12);
  EXPECT_NO_THROW(LoadStlMeniscus(stl));
  stl.scale = 0.5 / std::sqrt(3.0) * (1.0 + 1e-9);
  EXPECT_THROW(LoadStlMeniscus(stl), StlFileError);
}

// The reference mesh: Smith et al. 2019 right lateral meniscus (metres,
// OpenSim axes: y superior).
const char kReferenceMesh[] =
    TESSERA_SOURCE_DIR "/tests/data/reference/smith2019-R-lateral-meniscus.stl";
constexpr double kReferenceScale = 0.6;

TEST(StlReaderTest, ReferenceMeshReadsAndCloses) {
  TriangleMesh mesh = ReadStl(kReferenceMesh, 1.0, kReferenceScale);
  EXPECT_EQ(mesh.triangles.size(), 3198u);
  EXPECT_FALSE(IsWatertight(mesh));  // a soup as read
  WeldVertices(&mesh, 1e-7 * BoundingBox(mesh).diagonal().norm());
  const HoleClosingReport report = CloseHoles(&mesh);
  std::cout << "[   INFO   ] reference mesh: " << mesh.vertices.size()
            << " vertices after welding, " << report.boundary_edges_before
            << " boundary edges, " << report.loops_closed << " holes closed\n";
  EXPECT_EQ(report.boundary_edges_after, 0);
  EXPECT_TRUE(IsWatertight(mesh));
}

TEST(StlReaderTest, ReferenceMeshSegments) {
  StlMeniscus stl;
  stl.path = kReferenceMesh;
  stl.scale = kReferenceScale;
  // OpenSim y (superior) becomes our z: a rotation by +90 deg about x.
  stl.rotation =
      Eigen::AngleAxisd(units::DegToRad(90.0), Eigen::Vector3d::UnitX()).toRotationMatrix();
  const TriangleMesh mesh = LoadStlMeniscus(stl);
  EXPECT_TRUE(FindBoundaryEdges(mesh).empty());

  AngularSegmentationOptions options;  // 12 deg cells
  const AngularSegmentation segmentation = SegmentAngularly(mesh, options);
  double mass = 0.0;
  for (const SegmentCell& cell : segmentation.cells) mass += cell.mass.mass;
  const double volume = SignedVolume(mesh);
  std::cout << "[   INFO   ] reference mesh: " << segmentation.cells.size()
            << " cells of 12 deg, volume " << volume * 1e9 << " mm^3, mass " << mass * 1e3
            << " g\n";
  // A C-shaped meniscus spans well over half a turn and less than a full one
  // about C: between 180/12 = 15 and 360/12 = 30 cells.
  EXPECT_GE(segmentation.cells.size(), 15u);
  EXPECT_LE(segmentation.cells.size(), 30u);
  EXPECT_GT(volume, 0.0);
  EXPECT_LT(std::abs(mass / (options.density * volume) - 1.0), 1e-9);
}

}  // namespace
}  // namespace tessera
