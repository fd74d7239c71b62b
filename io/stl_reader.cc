#include "io/stl_reader.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/angular_segmentation.h"
#include "engine/mesh_repair.h"

namespace tessera {
namespace {

constexpr std::size_t kBinaryHeaderBytes = 80;
constexpr std::size_t kBinaryFacetBytes = 50;  // normal, 3 vertices (12 float32), uint16

// Weld tolerance relative to the bounding-box diagonal (LoadStlMeniscus).
constexpr double kRelativeWeldTolerance = 1e-7;
// The bounding-box diagonal a specimen's mesh may have (LoadStlMeniscus), m.
constexpr double kMinimumSize = 1e-3;
constexpr double kMaximumSize = 0.5;

std::uint32_t ReadUint32Le(const char* bytes) {
  const auto* u = reinterpret_cast<const unsigned char*>(bytes);
  return static_cast<std::uint32_t>(u[0]) | (static_cast<std::uint32_t>(u[1]) << 8) |
         (static_cast<std::uint32_t>(u[2]) << 16) | (static_cast<std::uint32_t>(u[3]) << 24);
}

float ReadFloat32Le(const char* bytes) {
  const std::uint32_t bits = ReadUint32Le(bytes);
  float value;
  static_assert(sizeof(value) == sizeof(bits), "float must be 32 bits");
  std::memcpy(&value, &bits, sizeof(value));
  return value;
}

bool IsBinary(const std::string& contents) {
  if (contents.size() < kBinaryHeaderBytes + 4) return false;
  const std::uint64_t count = ReadUint32Le(contents.data() + kBinaryHeaderBytes);
  return contents.size() == kBinaryHeaderBytes + 4 + kBinaryFacetBytes * count;
}

TriangleMesh ParseBinary(const std::string& path, const std::string& contents,
                         double metres_per_file_unit) {
  const std::uint32_t count = ReadUint32Le(contents.data() + kBinaryHeaderBytes);
  TriangleMesh mesh;
  mesh.vertices.reserve(3 * std::size_t{count});
  mesh.triangles.reserve(count);
  for (std::uint32_t f = 0; f < count; ++f) {
    // The facet normal (the first 3 floats) is skipped.
    const char* facet = contents.data() + kBinaryHeaderBytes + 4 + kBinaryFacetBytes * f;
    const int first = static_cast<int>(mesh.vertices.size());
    for (int v = 0; v < 3; ++v) {
      const char* xyz = facet + 12 * (v + 1);
      const Eigen::Vector3d p(ReadFloat32Le(xyz), ReadFloat32Le(xyz + 4), ReadFloat32Le(xyz + 8));
      if (!p.allFinite()) {
        throw StlFileError(path + ": facet " + std::to_string(f) +
                                 " has a non-finite vertex");
      }
      mesh.vertices.push_back(metres_per_file_unit * p);
    }
    mesh.triangles.push_back({first, first + 1, first + 2});
  }
  return mesh;
}

std::string Lowercase(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// Line-by-line tokenizer for ASCII STL that reports faults with file and line.
class AsciiStlParser {
 public:
  AsciiStlParser(const std::string& path, const std::string& contents)
      : path_(path), input_(contents) {}

  TriangleMesh Parse(double metres_per_file_unit) {
    NextLine();
    if (Keyword(0) != "solid") Fail("expected 'solid'");
    TriangleMesh mesh;
    while (true) {
      if (!NextLine()) Fail("unexpected end of file, expected 'facet' or 'endsolid'");
      const std::string keyword = Keyword(0);
      if (keyword == "endsolid") break;
      if (keyword != "facet" || Keyword(1) != "normal" || tokens_.size() != 5) {
        Fail("expected 'facet normal nx ny nz' or 'endsolid'");
      }
      for (int i = 2; i < 5; ++i) Number(i);
      Expect({"outer", "loop"});
      const int first = static_cast<int>(mesh.vertices.size());
      for (int v = 0; v < 3; ++v) {
        if (!NextLine() || Keyword(0) != "vertex" || tokens_.size() != 4) {
          Fail("expected 'vertex x y z' (facets must be triangles)");
        }
        mesh.vertices.emplace_back(metres_per_file_unit * Number(1),
                                   metres_per_file_unit * Number(2),
                                   metres_per_file_unit * Number(3));
      }
      Expect({"endloop"});
      Expect({"endfacet"});
      mesh.triangles.push_back({first, first + 1, first + 2});
    }
    return mesh;
  }

 private:
  // Reads the next non-blank line into tokens_; false at end of file.
  bool NextLine() {
    std::string line;
    while (std::getline(input_, line)) {
      ++line_number_;
      std::istringstream words(line);
      tokens_.assign(std::istream_iterator<std::string>(words),
                     std::istream_iterator<std::string>());
      if (!tokens_.empty()) return true;
    }
    tokens_.clear();
    return false;
  }

  std::string Keyword(std::size_t i) const {
    return i < tokens_.size() ? Lowercase(tokens_[i]) : std::string();
  }

  // The next line must consist of exactly `words`.
  void Expect(const std::vector<std::string>& words) {
    std::string wanted;
    for (const std::string& w : words) wanted += (wanted.empty() ? "" : " ") + w;
    if (!NextLine()) Fail("unexpected end of file, expected '" + wanted + "'");
    bool match = tokens_.size() == words.size();
    for (std::size_t i = 0; match && i < words.size(); ++i) match = Keyword(i) == words[i];
    if (!match) Fail("expected '" + wanted + "'");
  }

  double Number(std::size_t i) const {
    const std::string& token = tokens_[i];
    char* end = nullptr;
    const double value = std::strtod(token.c_str(), &end);
    if (end != token.c_str() + token.size() || !std::isfinite(value)) {
      Fail("'" + token + "' is not a finite number");
    }
    return value;
  }

  [[noreturn]] void Fail(const std::string& message) const {
    throw StlFileError(path_ + ":" + std::to_string(line_number_) + ": " + message);
  }

  const std::string& path_;
  std::istringstream input_;
  int line_number_ = 0;
  std::vector<std::string> tokens_;
};

}  // namespace

TriangleMesh ReadStl(const std::string& path, double metres_per_unit, double scale) {
  if (!(metres_per_unit > 0.0) || !(scale > 0.0)) {
    throw std::invalid_argument("ReadStl(" + path + "): metres_per_unit and scale must be > 0");
  }
  std::ifstream file(path, std::ios::binary);
  if (!file) throw StlFileError(path + ": cannot open");
  const std::string contents((std::istreambuf_iterator<char>(file)),
                             std::istreambuf_iterator<char>());
  if (file.bad()) throw StlFileError(path + ": read error");

  const double metres_per_file_unit = scale * metres_per_unit;
  if (IsBinary(contents)) return ParseBinary(path, contents, metres_per_file_unit);
  if (Lowercase(contents.substr(0, 5)) == "solid") {
    return AsciiStlParser(path, contents).Parse(metres_per_file_unit);
  }
  throw StlFileError(path +
                           ": not an STL file (not 84 + 50 n bytes for binary, and does "
                           "not start with 'solid')");
}

TriangleMesh LoadStlMeniscus(const StlMeniscus& stl) {
  if (!((stl.rotation.transpose() * stl.rotation - Eigen::Matrix3d::Identity())
            .cwiseAbs()
            .maxCoeff() <= 1e-9)) {
    throw std::invalid_argument("LoadStlMeniscus(" + stl.path +
                                "): rotation is not orthogonal");
  }
  TriangleMesh mesh = ReadStl(stl.path, stl.metres_per_unit, stl.scale);
  if (mesh.triangles.empty()) throw StlFileError(stl.path + ": no facets");
  // A meniscus or a cartilage sample is millimetres to centimetres across; a
  // mesh metres across is a wrong unit or scale (at 100 x a human meniscus
  // the contact samples alone take gigabytes).
  const double across = BoundingBox(mesh).diagonal().norm();
  if (!(across >= kMinimumSize && across <= kMaximumSize)) {
    char what[160];
    std::snprintf(what, sizeof(what),
                  ": the mesh is %.3g m across after unit and scale; a specimen is %g to %g m: check unit and scale",
                  across, kMinimumSize, kMaximumSize);
    throw StlFileError(stl.path + what);
  }

  WeldVertices(&mesh, kRelativeWeldTolerance * across);
  const HoleClosingReport holes = CloseHoles(&mesh);
  if (holes.boundary_edges_after != 0) {
    throw StlFileError(stl.path + ": " + std::to_string(holes.boundary_edges_after) +
                             " boundary edges remain after closing holes");
  }
  TransformMesh(stl.rotation, stl.translation, &mesh);
  OrientOutward(&mesh);
  if (stl.center_on_com) {
    const Eigen::Vector3d p_MoScm_M = ComputeMassProperties(mesh, 1.0).p_center_of_mass;
    TransformMesh(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-p_MoScm_M.x(), -p_MoScm_M.y(), 0.0),
                  &mesh);
  }
  return mesh;
}

}  // namespace tessera
