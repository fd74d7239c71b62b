#include "io/indentation_yaml.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "engine/units.h"
#include "io/specimen_yaml.h"

namespace tessera {
namespace {

// Unit conversions are one product each: rounding only.
constexpr double kRelativeTolerance = 1e-12;

const char kSite[] = R"(schema_version: 1
site: test-site
knee: 11L
side: lateral
layer:
  thickness_mm: 2.54
  piece_size_mm: 0.25
  patch_radius_mm: 1.5
indenter:
  radius_mm: 1
  moving_mass_g: 20
contact:
  stiffness_N_per_mm_pow: 30
  exponent: 2
bond:
  k_z_N_per_mm: 50
trials:
  - name: ramp
    load: {shape: ramp, preload_N: 0, rate_N_per_s: 0.472, force_max_N: 2.36, duration_s: 5}
    thesis_depth_mm: 0.302
  - name: hold
    load: {shape: recorded, times_s: [0, 5, 6], forces_N: [0, 2.36, 2.36]}
)";

TEST(IndentationYamlTest, LoadsASiteInSi) {
  const IndentationSiteDescription s = ParseIndentationSiteYaml(kSite, "site.yaml");
  EXPECT_EQ(s.name, "test-site");
  EXPECT_EQ(s.knee, "11L");
  EXPECT_EQ(s.side, MeniscusSide::kLateral);
  EXPECT_NEAR(s.rig.grid.thickness, 2.54e-3, kRelativeTolerance * 2.54e-3);
  EXPECT_NEAR(s.rig.grid.piece_size, 0.25e-3, kRelativeTolerance * 0.25e-3);
  EXPECT_NEAR(s.rig.grid.patch_radius, 1.5e-3, kRelativeTolerance * 1.5e-3);
  EXPECT_EQ(s.rig.grid.density, CartilageGridGeometry().density);  // default
  EXPECT_NEAR(s.rig.indenter_radius, 1e-3, kRelativeTolerance * 1e-3);
  EXPECT_NEAR(s.rig.moving_mass, 0.020, kRelativeTolerance * 0.020);
  // 30 N/mm^2 = 30 * 1000^2 N/m^2.
  EXPECT_NEAR(s.rig.contact.stiffness, 30e6, kRelativeTolerance * 30e6);
  EXPECT_EQ(s.rig.contact.exponent, 2.0);
  EXPECT_EQ(s.rig.contact.mu_static, 0.0);  // frictionless by default
  EXPECT_EQ(s.rig.contact.mu_dynamic, 0.0);
  ASSERT_TRUE(s.rig.bond.has_value());
  EXPECT_NEAR(s.rig.bond->k_z, 50e3, kRelativeTolerance * 50e3);
  EXPECT_EQ(s.rig.bond->k_theta, FieldElementParameters().k_theta);  // the element's default
  ASSERT_EQ(s.trials.size(), 2u);
  EXPECT_EQ(s.trials[0].name, "ramp");
  EXPECT_EQ(s.trials[0].load.shape, LoadShape::kRamp);
  EXPECT_EQ(s.trials[0].load.force_max, 2.36);
  ASSERT_TRUE(s.trials[0].thesis_depth.has_value());
  EXPECT_NEAR(*s.trials[0].thesis_depth, 0.302e-3, kRelativeTolerance * 0.302e-3);
  EXPECT_EQ(s.trials[1].load.shape, LoadShape::kRecorded);
  EXPECT_FALSE(s.trials[1].thesis_depth.has_value());
}

TEST(IndentationYamlTest, DefaultsAreTheThesisModel) {
  // Only the required keys: 0.5 mm pieces fixed to the bone, Table 1's law
  // without friction.
  const IndentationSiteDescription s = ParseIndentationSiteYaml(R"(schema_version: 1
site: s
side: medial
layer: {thickness_mm: 2}
indenter: {radius_mm: 2}
trials:
  - {name: r, load: {shape: ramp, rate_N_per_s: 1.89, force_max_N: 9.45, duration_s: 5}}
)", "s.yaml");
  EXPECT_TRUE(s.knee.empty());
  EXPECT_FALSE(s.rig.bond.has_value());
  EXPECT_EQ(s.rig.grid.piece_size, CartilageGridGeometry().piece_size);
  const PenaltyContactLaw table1 = IndentationRig::FrictionlessTable1Law();
  EXPECT_NEAR(s.rig.contact.stiffness, table1.stiffness, kRelativeTolerance * table1.stiffness);
  EXPECT_EQ(s.rig.contact.exponent, table1.exponent);
  EXPECT_EQ(s.rig.contact.mu_static, 0.0);
}

// The error's line and key for a site with `from` replaced by `to`.
void ExpectError(const std::string& from, const std::string& to, int line, const std::string& key,
                 const std::string& what) {
  std::string text = kSite;
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  try {
    ParseIndentationSiteYaml(text, "site.yaml");
    ADD_FAILURE() << "no error for " << to;
  } catch (const SpecimenYamlError& e) {
    EXPECT_EQ(e.file(), "site.yaml");
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(IndentationYamlTest, BadInputNamesFileLineAndKey) {
  ExpectError("  piece_size_mm: 0.25", "  piece_size: 0.25", 7, "layer.piece_size", "unknown key");
  // A missing key is reported at its mapping's own key (line 5, layer:).
  ExpectError("  thickness_mm: 2.54\n", "", 5, "layer.thickness_mm", "missing required key");
  ExpectError("  radius_mm: 1\n", "  radius_mm: -1\n", 10, "indenter.radius_mm", "out of range");
  ExpectError("  radius_mm: 1\n", "  radius_mm: one\n", 10, "indenter.radius_mm", "wrong type");
  ExpectError("  exponent: 2\n", "  exponent: 1\n", 14, "contact.exponent", "out of range");
  ExpectError("  k_z_N_per_mm: 50", "  k_z_N_per_mm: -50", 16, "bond.k_z_N_per_mm", "out of range");
  ExpectError("side: lateral", "side: left", 4, "side", "must be one of medial|lateral");
  // 1.5 mm: below the 2 mm diameter but beyond the 1 mm radius.
  ExpectError("    thesis_depth_mm: 0.302", "    thesis_depth_mm: 1.5", 20,
              "trials[0].thesis_depth_mm", "below both the layer's thickness and the indenter's radius");
  ExpectError("  patch_radius_mm: 1.5", "  patch_radius_mm: 90", 8, "layer.patch_radius_mm",
              "at most 316");
  ExpectError("  exponent: 2\n", "  exponent: 400\n", 14, "contact.exponent", "out of range");
  ExpectError("forces_N: [0, 2.36, 2.36]", "forces_N: [0, -2.36, 2.36]", 22,
              "trials[1].load.forces_N[1]", "must be >= 0");
  ExpectError("  - name: hold", "  - name: ramp", 21, "trials[1].name", "given twice");
  ExpectError("schema_version: 1", "schema_version: 2", 1, "schema_version", "unsupported");
  ExpectError("    load: {shape: ramp,", "    load: {shape: spiral,", 19, "trials[0].load.shape",
              "must be one of sine|ramp|recorded");
}

TEST(IndentationYamlTest, AnEmptyListOfTrialsIsBadInput) {
  try {
    ParseIndentationSiteYaml("schema_version: 1\nsite: s\nside: medial\nlayer: {thickness_mm: 2}\n"
                             "indenter: {radius_mm: 2}\ntrials: []\n",
                             "s.yaml");
    ADD_FAILURE() << "no error";
  } catch (const SpecimenYamlError& e) {
    EXPECT_EQ(e.line(), 6) << e.what();
    EXPECT_EQ(e.key(), "trials");
    EXPECT_NE(std::string(e.what()).find("empty"), std::string::npos) << e.what();
  }
}

TEST(IndentationYamlTest, AnUnreadableFileIsBadInput) {
  EXPECT_THROW(LoadIndentationSiteYaml("/nonexistent/site.yaml"), SpecimenYamlError);
}

TEST(IndentationYamlTest, LoadsTheShippedSites) {
  // specimens/cartilage/: Table 11's six sites, each one ramp with the
  // thesis's depth.
  for (const char* name : {"table11-lateral-1mm-a", "table11-lateral-1mm-b", "table11-lateral-2mm",
                           "table11-medial-2mm-a", "table11-medial-1mm", "table11-medial-2mm-b"}) {
    const IndentationSiteDescription s = LoadIndentationSiteYaml(
        std::string(TESSERA_SOURCE_DIR) + "/specimens/cartilage/" + name + ".yaml");
    EXPECT_EQ(s.name, name);
    ASSERT_EQ(s.trials.size(), 1u);
    EXPECT_TRUE(s.trials[0].thesis_depth.has_value());
    EXPECT_FALSE(s.rig.bond.has_value());
  }
}

}  // namespace
}  // namespace tessera
