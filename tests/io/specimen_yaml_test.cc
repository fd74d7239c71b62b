// Tests for io/specimen_yaml.cc (the specimen YAML loader) and, since the
// loader is their only producer from files, for the FieldElementParameters
// helpers of engine/field_element_parameters.cc.
#include "io/specimen_yaml.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "engine/field_element_parameters.h"
#include "engine/units.h"
#include "io/specimen_pipeline.h"

namespace tessera {
namespace {

// EXPECT_CONTAINS(text, part): text holds part (printing text when not).
#define EXPECT_CONTAINS(text, part)                                          \
  do {                                                                       \
    const std::string tessera_text_ = (text);                                \
    const std::string tessera_part_ = (part);                                \
    EXPECT_NE(tessera_text_.find(tessera_part_), std::string::npos)          \
        << "  text: " << tessera_text_ << "\n  expected to contain: " << tessera_part_; \
  } while (0)

constexpr double kPi = 3.14159265358979323846;
// 1 N*mm/deg = 1e-3 N*m / (pi/180 rad) = 1e-3 * 180/pi N*m/rad.
constexpr double kNmPerRadPerNmmPerDeg = 1e-3 * 180.0 / kPi;  // 0.0572957795

std::string SpecimenPath(const std::string& name) {
  return std::string(TESSERA_SOURCE_DIR) + "/specimens/base/" + name + ".yaml";
}

// Relative tolerance check.
void ExpectRel(double actual, double expected, double rel = 1e-9) {
  EXPECT_NEAR(actual, expected, std::abs(expected) * rel + 1e-15) << "expected " << expected;
}

// ---------------------------------------------------------------------------
// FieldElementParameters

TEST(FieldElementParameters, ArrayOrderIsAppendixAPar) {
  FieldElementParameters p;
  p.k_theta = 1;
  p.k_theta_r = 2;
  p.k_theta_z = 3;
  p.k_r = 4;
  p.k_rz = 5;
  p.k_z = 6;
  p.t_theta = 7;
  p.t_r = 8;
  p.t_z = 9;
  p.toe_half_length = 10;  // PAR[9]: the nonlinear length
  p.damping_ratio = 11;    // PAR[10]: the damping ratio
  const auto a = p.ToArray();
  for (int i = 0; i < FieldElementParameters::kCount; ++i) EXPECT_EQ(a[i], i + 1.0);
  const FieldElementParameters q = FieldElementParameters::FromArray(a);
  EXPECT_EQ(q.ToArray(), a);
  EXPECT_EQ(q.toe_half_length, 10);
  EXPECT_EQ(q.damping_ratio, 11);
}

TEST(FieldElementParameters, Names) {
  const auto& n = FieldElementParameters::Names();
  const char* expected[] = {"k_theta", "k_theta_r", "k_theta_z", "k_r", "k_rz", "k_z",
                            "t_theta", "t_r", "t_z", "toe_half_length", "damping_ratio"};
  ASSERT_EQ(n.size(), 11u);
  for (int i = 0; i < 11; ++i) EXPECT_STREQ(n[i], expected[i]);
}

TEST(FieldElementParameters, IsValid) {
  std::string error;
  EXPECT_TRUE(FieldElementParameters().IsValid(&error)) << error;
  EXPECT_TRUE(FieldElementParameters().IsValid(nullptr));

  FieldElementParameters negative;
  negative.k_r = -1.0;
  EXPECT_FALSE(negative.IsValid(&error));
  EXPECT_CONTAINS(error, "k_r");

  FieldElementParameters damping;
  damping.damping_ratio = -0.1;
  EXPECT_FALSE(damping.IsValid(&error));
  EXPECT_CONTAINS(error, "damping_ratio");

  FieldElementParameters toe;
  toe.toe_half_length = -1e-6;
  EXPECT_FALSE(toe.IsValid(&error));
  EXPECT_CONTAINS(error, "toe_half_length");

  // All entries >= 0 but the coupling exceeds sqrt(k_theta * k_r): indefinite.
  FieldElementParameters indefinite;
  indefinite.k_theta = 1e3;
  indefinite.k_r = 1e3;
  indefinite.k_theta_r = 2e3;
  EXPECT_FALSE(indefinite.IsValid(&error));
  EXPECT_CONTAINS(error, "positive semi-definite");

  // Singular but semi-definite (k_theta_r^2 == k_theta * k_r) is accepted.
  FieldElementParameters singular;
  singular.k_theta = 1e3;
  singular.k_r = 1e3;
  singular.k_theta_r = 1e3;
  singular.k_theta_z = 0;
  singular.k_rz = 0;
  EXPECT_TRUE(singular.IsValid(&error)) << error;

  FieldElementParameters nan;
  nan.t_z = std::nan("");
  EXPECT_FALSE(nan.IsValid(&error));
}

// ---------------------------------------------------------------------------
// The shipped specimens.

TEST(SpecimenYaml, Loads11LMedialWide) {
  const SpecimenDescription d = LoadSpecimenYaml(SpecimenPath("11L-medial-wide"));
  EXPECT_EQ(d.name, "11L-medial-wide");
  EXPECT_EQ(d.knee, "11L");
  EXPECT_EQ(d.side, MeniscusSide::kMedial);
  EXPECT_FALSE(d.synthetic);
  EXPECT_EQ(d.source_file, SpecimenPath("11L-medial-wide"));
  ASSERT_TRUE(d.parametric.has_value());
  EXPECT_FALSE(d.stl.has_value());
  // 9.0 mm = 9.0e-3 m; 7.5 mm = 7.5e-3 m; 240 deg = 240 * pi/180 = 4.18879 rad.
  ExpectRel(d.parametric->centerline_semi_axis_x, 9.0e-3);
  ExpectRel(d.parametric->centerline_semi_axis_y, 7.5e-3);
  ExpectRel(d.parametric->arc_span, 4.1887902047863905);
  // Unlisted parametric keys keep the struct defaults.
  ExpectRel(d.parametric->radial_width, ParametricMeniscus().radial_width);
  EXPECT_EQ(d.parametric->sweep_divisions, ParametricMeniscus().sweep_divisions);

  // 12 deg = 12 * pi/180 = 0.20943951 rad; offset [0, -2] mm = [0, -2e-3] m.
  ExpectRel(d.segmentation.cell_angle, 0.20943951023931956);
  EXPECT_EQ(d.segmentation.center_offset.x(), 0.0);
  ExpectRel(d.segmentation.center_offset.y(), -2e-3);
  EXPECT_FALSE(d.segmentation.start_angle.has_value());
  ExpectRel(d.segmentation.density, 1100.0);

  // 5000 N/mm^2.25 = 5000 * (1000 mm/m)^2.25 = 5000 * 5.6234133e6 = 2.8117066e10 N/m^2.25.
  ExpectRel(d.contact.stiffness, 2.8117066259517455e10);
  ExpectRel(d.contact.exponent, 2.25);
  ExpectRel(d.contact.damping, 2.5);  // N*s/m, no conversion
  ExpectRel(d.contact.dmax, 1e-6);    // 0.001 mm = 1e-6 m

  EXPECT_EQ(d.vblock.width, VBlockWidth::kWide);
  ExpectRel(d.vblock.support_width, 12e-3);  // default chord: 12 mm
  ExpectRel(d.vblock.thickness, 12e-3);      // wide: 12 mm thick (docs/vblock.md)

  ASSERT_EQ(d.parameter_sets.size(), 5u);
  for (const char* name : {"initial", "optimized", "nominal_mean", "nominal_median", "nominal_average"}) {
    EXPECT_EQ(d.parameter_sets.count(name), 1u) << name;
  }
  const ParameterSet& init = d.parameter_sets.at("initial");
  // 408 N/mm = 408e3 N/m.
  ExpectRel(init.tissue.k_theta, 408e3);
  // 46.75 N*mm/deg = 46.75e-3 * 180/pi N*m/rad = 2.6785777 N*m/rad.
  ExpectRel(init.tissue.t_z, 2.6785776922365985);
  ExpectRel(init.tissue.t_z, 46.75 * kNmPerRadPerNmmPerDeg);
  // 0.01 mm = 1e-5 m; -0.1 mm = -1e-4 m.
  ExpectRel(init.tissue.toe_half_length, 1e-5);
  ExpectRel(init.initial_displacement, -1e-4);

  const ParameterSet& opt = d.parameter_sets.at("optimized");
  // Table 4: K_theta 1093 N/mm = 1.093e6 N/m; K_theta_r 1.83 N/mm = 1830 N/m.
  ExpectRel(opt.tissue.k_theta, 1.093e6);
  ExpectRel(opt.tissue.k_theta_r, 1830.0);
  // T_z 50* N*mm/deg (at its bound) = 50e-3 * 180/pi = 2.8647890 N*m/rad.
  ExpectRel(opt.tissue.t_z, 2.8647889756541161);
  // T_theta 2.58 N*mm/deg = 2.58e-3 * 57.29578 = 0.14782311 N*m/rad.
  ExpectRel(opt.tissue.t_theta, 0.14782311114375238);
  ExpectRel(opt.tissue.damping_ratio, 0.225);           // s
  ExpectRel(opt.tissue.toe_half_length, 0.0336e-3);     // 0.0336 mm
  ExpectRel(opt.initial_displacement, 0.69e-3);         // 0.69 mm

  // Table 9 "Average": K_theta 1396 N/mm, DR 0.236; x_l and iDisp copied
  // from the optimized set.
  const ParameterSet& avg = d.parameter_sets.at("nominal_average");
  ExpectRel(avg.tissue.k_theta, 1.396e6);
  ExpectRel(avg.tissue.damping_ratio, 0.236);
  ExpectRel(avg.tissue.toe_half_length, opt.tissue.toe_half_length);
  ExpectRel(avg.initial_displacement, opt.initial_displacement);

  ASSERT_EQ(d.trials.size(), 3u);  // 11LMedsine102, 11LMed2 (modelled) and 11LMed1 (Table 2)
  EXPECT_EQ(d.trials[0].name, "11LMedsine102");
  EXPECT_EQ(d.trials[0].role, "fit");
  EXPECT_EQ(d.trials[0].load.shape, LoadShape::kSine);
  ExpectRel(d.trials[0].load.frequency, 0.2);
  ExpectRel(d.trials[0].load.force_min, 4.0);
  ExpectRel(d.trials[0].load.force_max, 50.0);
  ExpectRel(d.trials[0].load.duration, 20.0);
  EXPECT_FALSE(d.trials[0].data.has_value());
  EXPECT_FALSE(d.trials[0].initial_displacement.has_value());
  EXPECT_EQ(d.trials[1].name, "11LMed2");
  EXPECT_EQ(d.trials[1].role, "validate");
  EXPECT_EQ(d.trials[1].load.shape, LoadShape::kRamp);
  ExpectRel(d.trials[1].load.rate, 8.0);
  ExpectRel(d.trials[1].load.preload, 0.1);
  ExpectRel(d.trials[1].load.duration, 5.0);
  EXPECT_EQ(d.trials[1].load.force_max, 0.0);
}

TEST(SpecimenYaml, Loads2RLateralWide) {
  const SpecimenDescription d = LoadSpecimenYaml(SpecimenPath("2R-lateral-wide"));
  EXPECT_EQ(d.side, MeniscusSide::kLateral);
  EXPECT_EQ(d.vblock.width, VBlockWidth::kWide);
  ASSERT_TRUE(d.parametric.has_value());
  // parametric: {} gives the struct defaults (canine lateral).
  ExpectRel(d.parametric->centerline_semi_axis_x, ParametricMeniscus().centerline_semi_axis_x);
  ExpectRel(d.parametric->arc_span, ParametricMeniscus().arc_span);
  const ParameterSet& opt = d.parameter_sets.at("optimized");
  // Table 5: K_theta 5780 N/mm = 5.78e6 N/m; T_theta 33.8 N*mm/deg =
  // 33.8e-3 * 180/pi = 1.9365973 N*m/rad; iDisp -0.833 mm = -8.33e-4 m.
  ExpectRel(opt.tissue.k_theta, 5.78e6);
  ExpectRel(opt.tissue.t_theta, 1.9365973475421823);
  ExpectRel(opt.initial_displacement, -0.833e-3);
  ASSERT_EQ(d.trials.size(), 4u);  // 2RLatWsine, 2rLatW2 (modelled), 2RlatW, 2RlatW3
  EXPECT_EQ(d.trials[0].name, "2RLatWsine");
  EXPECT_EQ(d.trials[1].name, "2rLatW2");
}

TEST(SpecimenYaml, Loads2RLateralNarrow) {
  const SpecimenDescription d = LoadSpecimenYaml(SpecimenPath("2R-lateral-narrow"));
  EXPECT_EQ(d.vblock.width, VBlockWidth::kNarrow);
  ExpectRel(d.vblock.support_width, 12e-3);  // default chord: 12 mm for both widths
  ExpectRel(d.vblock.thickness, 6e-3);       // narrow: 6 mm thick (docs/vblock.md)
  const ParameterSet& opt = d.parameter_sets.at("optimized");
  // Table 6: T_r 18.7 N*mm/deg = 18.7e-3 * 180/pi = 1.0714310 N*m/rad;
  // T_z 114 N*mm/deg = 0.114 * 180/pi = 6.5317189 N*m/rad; x_l 0.00675 mm.
  ExpectRel(opt.tissue.t_r, 1.0714310768946394);
  ExpectRel(opt.tissue.t_z, 6.5317188644913847);
  ExpectRel(opt.tissue.toe_half_length, 6.75e-6);
  ExpectRel(opt.initial_displacement, 0.05e-3);
  ASSERT_EQ(d.trials.size(), 2u);
  EXPECT_EQ(d.trials[0].name, "2RLatNsine");
  EXPECT_EQ(d.trials[1].name, "2RLatN");
}

TEST(SpecimenYaml, Loads14LLateralNarrow) {
  const SpecimenDescription d = LoadSpecimenYaml(SpecimenPath("14L-lateral-narrow"));
  EXPECT_EQ(d.knee, "14L");
  EXPECT_EQ(d.vblock.width, VBlockWidth::kNarrow);
  const ParameterSet& opt = d.parameter_sets.at("optimized");
  // Table 7: K_z 92.6 N/mm = 92600 N/m; x_l 0.0922 mm = 9.22e-5 m;
  // iDisp 0.287 mm = 2.87e-4 m; DR 0.211 s.
  ExpectRel(opt.tissue.k_z, 92600.0);
  ExpectRel(opt.tissue.toe_half_length, 9.22e-5);
  ExpectRel(opt.initial_displacement, 2.87e-4);
  ExpectRel(opt.tissue.damping_ratio, 0.211);
  // Table 9 "Median": T_z 33.6 N*mm/deg = 0.0336 * 180/pi = 1.9251382 N*m/rad.
  ExpectRel(d.parameter_sets.at("nominal_median").tissue.t_z, 1.9251381916395663);
  ASSERT_EQ(d.trials.size(), 5u);  // 14Llateralnsine02, 14Llateraln2 (modelled), 14Llateraln3, n4, nsine2
  EXPECT_EQ(d.trials[0].name, "14Llateralnsine02");
  EXPECT_EQ(d.trials[1].name, "14Llateraln2");
}

TEST(SpecimenYaml, EveryShippedSetIsValid) {
  for (const char* name : {"11L-medial-wide", "2R-lateral-wide", "2R-lateral-narrow", "14L-lateral-narrow"}) {
    const SpecimenDescription d = LoadSpecimenYaml(SpecimenPath(name));
    for (const auto& [set_name, set] : d.parameter_sets) {
      std::string error;
      EXPECT_TRUE(set.tissue.IsValid(&error)) << name << " " << set_name << ": " << error;
    }
  }
}

// ---------------------------------------------------------------------------
// Inline documents.

const char* kMinimal =
    "schema_version: 1\n"        // 1
    "specimen: test\n"           // 2
    "knee: 11L\n"                // 3
    "side: lateral\n"            // 4
    "geometry:\n"                // 5
    "  parametric: {}\n";        // 6

TEST(SpecimenYaml, MinimalDocumentTakesDefaults) {
  const SpecimenDescription d = ParseSpecimenYaml(kMinimal, "minimal.yaml", "");
  EXPECT_EQ(d.name, "test");
  EXPECT_EQ(d.source_file, "minimal.yaml");
  EXPECT_TRUE(d.trials.empty());
  ASSERT_EQ(d.parameter_sets.size(), 1u);
  const ParameterSet& init = d.parameter_sets.at("initial");
  // Thesis initial values: 52.5 N/mm = 52500 N/m; 39.75 N*mm/deg =
  // 39.75e-3 * 180/pi = 2.2775072 N*m/rad; DR 0.4 s; x_l 0.01 mm; iDisp -0.1 mm.
  ExpectRel(init.tissue.k_theta_r, 52500.0);
  ExpectRel(init.tissue.t_r, 2.277507235645022);
  ExpectRel(init.tissue.damping_ratio, 0.4);
  ExpectRel(init.tissue.toe_half_length, 1e-5);
  ExpectRel(init.initial_displacement, -1e-4);
  ExpectRel(d.contact.stiffness, ContactParameters().stiffness);
  ExpectRel(d.vise.friction_arm, ViseDescription().friction_arm);
  EXPECT_EQ(d.alignment.max_increments, AlignmentDescription().max_increments);
}

TEST(SpecimenYaml, ParameterSetsInheritFromInitial) {
  const std::string text = std::string(kMinimal) +
                           "parameter_sets:\n"
                           "  stiff:\n"
                           "    k_theta_N_per_mm: 2000\n"
                           "  initial:\n"
                           "    k_r_N_per_mm: 100\n"
                           "    initial_displacement_mm: 0.5\n";
  const SpecimenDescription d = ParseSpecimenYaml(text, "inherit.yaml", "");
  const ParameterSet& stiff = d.parameter_sets.at("stiff");
  ExpectRel(stiff.tissue.k_theta, 2e6);              // its own
  ExpectRel(stiff.tissue.k_r, 1e5);                  // from this file's initial (listed after it)
  ExpectRel(stiff.initial_displacement, 0.5e-3);     // from initial
  ExpectRel(stiff.tissue.k_z, 330e3);                // thesis initial via initial
  ExpectRel(d.parameter_sets.at("initial").tissue.k_theta, 408e3);
}

TEST(SpecimenYaml, ContactStiffnessFollowsExponent) {
  const std::string text = std::string(kMinimal) + "contact: {stiffness_N_per_mm_pow: 100, exponent: 2}\n";
  // 100 N/mm^2 = 100 * (1000 mm/m)^2 = 1e8 N/m^2.
  ExpectRel(ParseSpecimenYaml(text, "c.yaml", "").contact.stiffness, 1e8);
  const std::string only_exp = std::string(kMinimal) + "contact: {exponent: 1.5}\n";
  // Default 5000 N/mm^1.5 = 5000 * 1000^1.5 = 1.5811388e8 N/m^1.5.
  ExpectRel(ParseSpecimenYaml(only_exp, "c.yaml", "").contact.stiffness, 5000.0 * std::pow(1000.0, 1.5));
}

TEST(SpecimenYaml, StlAndDataPathsResolveAgainstTheYamlFolder) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "tessera_specimen_yaml_test";
  fs::create_directories(dir / "meshes");
  std::ofstream(dir / "meshes" / "m.stl") << "solid m\nendsolid m\n";
  std::ofstream(dir / "t1.csv") << "time_s,force_N,displacement_mm\n";
  const fs::path yaml = dir / "s.yaml";
  std::ofstream(yaml) << "schema_version: 1\n"
                         "specimen: stl-test\n"
                         "knee: 2R\n"
                         "side: medial\n"
                         "synthetic: true\n"
                         "manifest: manifest.json\n"
                         "geometry:\n"
                         "  stl: {file: meshes/m.stl, unit: mm, scale: 2, rotation_deg: [0, 0, 90],\n"
                         "        translation_mm: [1, 2, 3], center_on_com: false}\n"
                         "segmentation: {start_angle_deg: 30}\n"
                         "vblock: {width: narrow, support_width_mm: 7, moving_mass_g: 25, edge_end_above_horns_mm: 2}\n"
                         "trials:\n"
                         "  - name: t1\n"
                         "    role: validate\n"
                         "    initial_displacement_mm: 0.25\n"
                         "    data: t1.csv\n"
                         "    load: {shape: recorded, times_s: [0, 1, 2], forces_N: [0.1, 5, 10]}\n";
  const SpecimenDescription d = LoadSpecimenYaml(yaml.string());
  ASSERT_TRUE(d.stl.has_value());
  EXPECT_FALSE(d.parametric.has_value());
  EXPECT_EQ(fs::path(d.stl->path), fs::absolute(dir / "meshes" / "m.stl").lexically_normal());
  ExpectRel(d.stl->metres_per_unit, 1e-3);
  ExpectRel(d.stl->scale, 2.0);
  // 90 deg about z maps x to y.
  EXPECT_NEAR((d.stl->rotation * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((d.stl->translation - Eigen::Vector3d(1e-3, 2e-3, 3e-3)).norm(), 0.0, 1e-15);
  EXPECT_FALSE(d.stl->center_on_com);
  ASSERT_TRUE(d.segmentation.start_angle.has_value());
  ExpectRel(*d.segmentation.start_angle, kPi / 6);  // 30 deg
  ExpectRel(d.vblock.support_width, 7e-3);          // given, overrides the default
  ExpectRel(d.vblock.moving_mass, 0.025);           // 25 g = 0.025 kg
  ExpectRel(d.vblock.edge_end_above_horns, 2e-3);   // 2 mm
  EXPECT_TRUE(d.synthetic);
  EXPECT_EQ(fs::path(d.manifest), fs::absolute(dir / "manifest.json").lexically_normal());
  ASSERT_EQ(d.trials.size(), 1u);
  ASSERT_TRUE(d.trials[0].data.has_value());
  EXPECT_EQ(fs::path(d.trials[0].data->file), fs::absolute(dir / "t1.csv").lexically_normal());
  ASSERT_TRUE(d.trials[0].initial_displacement.has_value());
  ExpectRel(*d.trials[0].initial_displacement, 0.25e-3);
  EXPECT_EQ(d.trials[0].load.shape, LoadShape::kRecorded);
  EXPECT_EQ(d.trials[0].load.forces.size(), 3u);
  ExpectRel(d.trials[0].load.duration, 2.0);  // recorded: defaults to the last time
  fs::remove_all(dir);
}

// ---------------------------------------------------------------------------
// Errors: each names the file, the 1-based line and the dotted key.

std::string ErrorOf(const std::string& text, const std::string& source = "bad.yaml") {
  try {
    ParseSpecimenYaml(text, source, "");
  } catch (const SpecimenYamlError& e) {
    const std::invalid_argument& base = e;  // derived from std::invalid_argument
    return base.what();
  }
  ADD_FAILURE() << "no SpecimenYamlError for:\n" << text;
  return "";
}

// drive: measured_load (default), command or recorded_command; the last
// needs the data's command column in a force unit (it drives a
// force-controlled model), else an error at the drive key.
TEST(SpecimenYaml, TheDriveKeyAndTheRecordedCommandsColumn) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("tessera_drive_test." + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "t.csv") << "time_s,displacement_mm,load_N,command_N\n";
  auto yaml = [](const std::string& data) {
    return std::string(kMinimal) + "trials:\n  - name: t\n    role: validate\n"
           "    load: {shape: ramp, rate_N_per_s: 8, preload_N: 0.1, force_max_N: 0, duration_s: 1}\n"
           "    data: {file: t.csv, " + data + "}\n";
  };
  using Drive = TrialDataDescription::Drive;
  EXPECT_EQ(ParseSpecimenYaml(yaml("columns: {}"), "d.yaml", dir.string()).trials[0].data->drive,
            Drive::kMeasuredLoad);
  EXPECT_EQ(ParseSpecimenYaml(yaml("drive: command"), "d.yaml", dir.string()).trials[0].data->drive,
            Drive::kCommand);
  EXPECT_EQ(ParseSpecimenYaml(yaml("columns: {command: command_N, command_unit: N}, drive: recorded_command"),
                              "d.yaml", dir.string())
                .trials[0]
                .data->drive,
            Drive::kRecordedCommand);
  for (const std::string& bad : {std::string("drive: recorded_command"),
                                 std::string("columns: {command: command_N, command_unit: mm}, drive: recorded_command")}) {
    try {
      ParseSpecimenYaml(yaml(bad), "d.yaml", dir.string());
      ADD_FAILURE() << "accepted " << bad;
    } catch (const SpecimenYamlError& e) {
      EXPECT_EQ(e.key(), "trials[0].data.drive") << e.what();
      EXPECT_NE(std::string(e.what()).find("recorded_command needs the data's command column"), std::string::npos)
          << e.what();
    }
  }
  try {
    ParseSpecimenYaml(yaml("drive: recorded"), "d.yaml", dir.string());
    ADD_FAILURE() << "accepted drive: recorded";
  } catch (const SpecimenYamlError& e) {
    EXPECT_EQ(e.key(), "trials[0].data.drive") << e.what();
  }
  fs::remove_all(dir);
}

TEST(SpecimenYaml, ErrorUnknownKey) {
  const std::string text = std::string(kMinimal) +
                           "contact:\n"                 // 7
                           "  exponent: 2.25\n"         // 8
                           "  stifness_N_per_mm_pow: 1\n";  // 9
  const std::string msg = ErrorOf(text, "unknown_key.yaml");
  EXPECT_CONTAINS(msg, "unknown_key.yaml:9:3: key 'contact.stifness_N_per_mm_pow': unknown key");
  EXPECT_CONTAINS(msg, "did you mean 'stiffness_N_per_mm_pow'");
}

TEST(SpecimenYaml, ErrorUnitlessParameterKeySuggestsTheUnit) {
  const std::string text = std::string(kMinimal) +
                           "parameter_sets:\n"    // 7
                           "  initial:\n"         // 8
                           "    k_theta: 408\n";  // 9
  const std::string msg = ErrorOf(text);
  EXPECT_CONTAINS(msg, "bad.yaml:9:");
  EXPECT_CONTAINS(msg, "key 'parameter_sets.initial.k_theta': unknown key");
  EXPECT_CONTAINS(msg, "k_theta_N_per_mm");
}

TEST(SpecimenYaml, ErrorMissingKey) {
  const std::string text =
      "schema_version: 1\n"   // 1
      "knee: 11L\n"           // 2
      "side: lateral\n"       // 3
      "geometry:\n"
      "  parametric: {}\n";
  const std::string msg = ErrorOf(text, "missing.yaml");
  // A missing top-level key is reported at the start of the document.
  EXPECT_CONTAINS(msg, "missing.yaml:1:1: key 'specimen': missing required key");
}

TEST(SpecimenYaml, ErrorMissingNestedKeyPointsAtItsParent) {
  const std::string text = std::string(kMinimal) +
                           "trials:\n"                   // 7
                           "  - name: a\n"               // 8
                           "    load: {shape: sine}\n";  // 9
  const std::string msg = ErrorOf(text);
  EXPECT_CONTAINS(msg, "bad.yaml:8:5: key 'trials[0].role': missing required key");
}

TEST(SpecimenYaml, ErrorWrongType) {
  const std::string text = std::string(kMinimal) +
                           "parameter_sets:\n"                 // 7
                           "  optimized:\n"                    // 8
                           "    k_r_N_per_mm: 103\n"           // 9
                           "    k_theta_N_per_mm: stiff\n";    // 10
  const std::string msg = ErrorOf(text, "wrong_type.yaml");
  EXPECT_CONTAINS(msg, "wrong_type.yaml:10:23: key 'parameter_sets.optimized.k_theta_N_per_mm': wrong type");
  EXPECT_CONTAINS(msg, "expected a number, got 'stiff'");
  // A quoted number is a string too.
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "contact: {exponent: \"2.25\"}\n"), "bad.yaml:7:21: key 'contact.exponent': wrong type");
  // So is a value tagged !!str, whatever its text (it was read as 12); and
  // for integers and truth values too.
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "contact: {exponent: !!str 2.25}\n"),
                  "bad.yaml:7:21: key 'contact.exponent': wrong type: expected a number, got the string '2.25'");
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "synthetic: !!str true\n"),
                  "bad.yaml:7:12: key 'synthetic': wrong type: expected true or false");
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "segmentation: {cell_angle_deg: !!str 30}\n"),
                  "key 'segmentation.cell_angle_deg': wrong type");
  // A number tagged as one is a number.
  EXPECT_EQ(ParseSpecimenYaml(std::string(kMinimal) + "contact: {exponent: !!float 2.25}\n", "ok.yaml", "")
                .contact.exponent,
            2.25);
}

TEST(SpecimenYaml, ErrorNegativeStiffness) {
  const std::string text = std::string(kMinimal) +
                           "parameter_sets:\n"                // 7
                           "  initial:\n"                     // 8
                           "    k_theta_N_per_mm: -408\n";    // 9
  const std::string msg = ErrorOf(text, "negative.yaml");
  EXPECT_CONTAINS(msg, "negative.yaml:9:23: key 'parameter_sets.initial.k_theta_N_per_mm': out of range");
  EXPECT_CONTAINS(msg, "-408 N/mm");
}

TEST(SpecimenYaml, ErrorIndefiniteStiffnessBlock) {
  const std::string text = std::string(kMinimal) +
                           "parameter_sets:\n"                       // 7
                           "  coupled:\n"                            // 8
                           "    k_theta_r_N_per_mm: 5000\n";         // 9
  const std::string msg = ErrorOf(text);
  EXPECT_CONTAINS(msg, "bad.yaml:8:3: key 'parameter_sets.coupled': out of range");
  EXPECT_CONTAINS(msg, "positive semi-definite");
}

TEST(SpecimenYaml, ErrorBadEnum) {
  const std::string text = std::string(kMinimal) +
                           "vblock:\n"             // 7
                           "  width: medium\n";    // 8
  const std::string msg = ErrorOf(text, "enum.yaml");
  EXPECT_CONTAINS(msg, "enum.yaml:8:10: key 'vblock.width': out of range");
  EXPECT_CONTAINS(msg, "narrow|wide");
  EXPECT_CONTAINS(msg, "'medium'");
}

TEST(SpecimenYaml, ErrorOtherRanges) {
  // exponent in (1, 10] (above, the SI stiffness k 1000^e overflows).
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "contact:\n  exponent: 1\n"), "bad.yaml:8:13: key 'contact.exponent': out of range: must be in (1, 10]");
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "contact:\n  exponent: 400\n"), "bad.yaml:8:13: key 'contact.exponent': out of range: must be in (1, 10]");
  // mu_dynamic <= mu_static.
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "contact:\n  mu_static: 0.2\n  mu_dynamic: 0.4\n"), "bad.yaml:9:15: key 'contact.mu_dynamic': out of range");
  // cell angle in (0, 90] deg.
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "segmentation:\n  cell_angle_deg: 120\n"), "bad.yaml:8:19: key 'segmentation.cell_angle_deg': out of range: must be in (0, 90] deg");
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "segmentation:\n  cell_angle_deg: 0\n"), "bad.yaml:8:19: key 'segmentation.cell_angle_deg': out of range");
  // An increment shorter than its 0.1 s lowering and the criterion's 0.1 s
  // window (the criterion read before the first force sample).
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "alignment:\n  settle_time_s: 0.15\n"),
                  "bad.yaml:8:18: key 'alignment.settle_time_s': out of range: must be in [0.2, 3600] s");
  // A key that does not belong to the load's shape.
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) +
                      "trials:\n  - name: a\n    role: fit\n    load: {shape: ramp, frequency_Hz: 0.2}\n"), "bad.yaml:10:25: key 'trials[0].load.frequency_Hz': unknown key");
  // Missing STL file.
  EXPECT_CONTAINS(ErrorOf("schema_version: 1\nspecimen: s\nknee: k\nside: medial\ngeometry:\n  stl: {file: nope.stl, unit: mm}\n"), "bad.yaml:6:15: key 'geometry.stl.file': out of range: file");
  // Both geometries.
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "  stl: {file: x.stl, unit: mm}\n"), "bad.yaml:7:3: key 'geometry.stl'");
  // Unsupported schema version.
  EXPECT_CONTAINS(ErrorOf("schema_version: 2\nspecimen: s\n"), "bad.yaml:1:17: key 'schema_version': out of range: unsupported schema_version 2");
  // Duplicate key.
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "knee: 2R\n"), "bad.yaml:7:1: key 'knee': duplicate key (first given at line 3)");
  // A second document would be ignored.
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "---\nfoo: 1\n"), "key '(root)': a second YAML document");
  EXPECT_NO_THROW(ParseSpecimenYaml(std::string(kMinimal) + "---\n", "trailing.yaml", ""));
  // synthetic needs a manifest.
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "synthetic: true\n"), "bad.yaml:1:1: key 'manifest': missing required key");
}

// The v-block's cross-checks (VBlock's geometry invariants), each at the key
// the user gave: the V must fit in the block's thickness (default mouth
// height 3 mm), its nadir slot must be narrower than its mouth, and its
// half-angle below 85 deg.
TEST(SpecimenYaml, ErrorVBlockGeometry) {
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "vblock:\n  thickness_mm: 2\n"),
                  "bad.yaml:8:17: key 'vblock.thickness_mm': out of range: thickness_mm (2) must be >= "
                  "v_mouth_height_mm (3)");
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "vblock:\n  v_mouth_height_mm: 13\n"),
                  "bad.yaml:8:22: key 'vblock.v_mouth_height_mm': out of range: thickness_mm (12)");
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "vblock:\n  nadir_slot_width_mm: 3.5\n"),
                  "bad.yaml:8:24: key 'vblock.nadir_slot_width_mm': out of range: nadir_slot_width_mm (3.5) "
                  "must be < v_mouth_height_mm (3)");
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "vblock:\n  v_half_angle_deg: 88\n"),
                  "bad.yaml:8:21: key 'vblock.v_half_angle_deg': out of range: must be in (0, 85] deg");
  // At the limits the loader accepts the geometry and so does the v-block.
  const SpecimenDescription d = ParseSpecimenYaml(
      std::string(kMinimal) + "vblock:\n  thickness_mm: 3\n  v_half_angle_deg: 85\n  nadir_slot_width_mm: 2.9\n",
      "edge.yaml", "");
  EXPECT_NO_THROW(PrepareSpecimen(d));
}

// Values in a number's type but far outside any experiment, which the engine
// could not run (an ODE abort at a density of 1e200, a vector of 1e302
// samples for a profile of 1e300 s), and names that would put outputs
// outside --out.
TEST(SpecimenYaml, ErrorPhysicalRangesAndUnsafeNames) {
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "segmentation:\n  density_kg_per_m3: 1e200\n"),
                  "bad.yaml:8:22: key 'segmentation.density_kg_per_m3': out of range: must be in [1, 100000] kg/m^3");
  // A density of 1e-300 (or 1e-6) had failed the run (exit 1: the step
  // matrix not positive definite) instead of naming the key.
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "segmentation:\n  density_kg_per_m3: 1e-300\n"),
                  "bad.yaml:8:22: key 'segmentation.density_kg_per_m3': out of range: must be in [1, 100000] kg/m^3");
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) +
                          "trials:\n  - name: a\n    role: fit\n    load: {shape: ramp, duration_s: 1e300}\n"),
                  "key 'trials[0].load.duration_s': out of range: must be in (0, 3600] s");
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "trials:\n  - name: a\n    role: fit\n"
                          "    load: {shape: recorded, times_s: [0, 4000], forces_N: [0, 1]}\n"),
                  "key 'trials[0].load.times_s[1]': out of range: must be in [0, 3600] s, got 4000 s");
  // The centre-line's C cannot close (the horns would meet).
  EXPECT_CONTAINS(ErrorOf("schema_version: 1\nspecimen: s\nknee: k\nside: medial\ngeometry:\n"
                          "  parametric: {arc_span_deg: 360}\n"),
                  "key 'geometry.parametric.arc_span_deg': out of range: must be in (0, 360) deg");
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "vblock:\n  clearance_mm: 100\n"),
                  "key 'vblock.clearance_mm': out of range: must be in [0, 1] mm");
  EXPECT_CONTAINS(ErrorOf("schema_version: 1\nspecimen: ../up\nknee: k\nside: medial\ngeometry:\n  parametric: {}\n"),
                  "bad.yaml:2:11: key 'specimen': out of range: '../up': it names output files");
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "trials:\n  - name: a/b\n    role: fit\n    load: {shape: ramp}\n"),
                  "bad.yaml:8:11: key 'trials[0].name': out of range: 'a/b': it names output files");
  EXPECT_CONTAINS(ErrorOf(std::string(kMinimal) + "trials:\n  - name: .hidden\n    role: fit\n    load: {shape: ramp}\n"),
                  "key 'trials[0].name': out of range");
}

TEST(SpecimenYaml, ErrorSyntax) {
  const std::string text = std::string(kMinimal) +
                           "contact:\n"                 // 7
                           "  exponent: 2.25: 3\n";     // 8
  const std::string msg = ErrorOf(text, "syntax.yaml");
  EXPECT_CONTAINS(msg, "syntax.yaml:8:");
  EXPECT_CONTAINS(msg, "key 'contact.exponent': syntax error");
}

TEST(SpecimenYaml, ErrorUnreadableFile) {
  const std::string path = std::string(TESSERA_SOURCE_DIR) + "/specimens/base/no-such-specimen.yaml";
  try {
    LoadSpecimenYaml(path);
    FAIL() << "no error";
  } catch (const SpecimenYamlError& e) {
    EXPECT_CONTAINS(std::string(e.what()), path + ":1:1: key '(root)': cannot read file");
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.line(), 1);
  }
}

TEST(SpecimenYaml, ErrorIsInvalidArgument) {
  EXPECT_THROW(ParseSpecimenYaml("schema_version: 1\n", "x.yaml", ""), std::invalid_argument);
  EXPECT_THROW(ParseSpecimenYaml("- a\n- b\n", "x.yaml", ""), SpecimenYamlError);
}

// ---------------------------------------------------------------------------
// Parameter-set files (calibrate's optimized_set.yaml, simulate --params).

// kMinimal with two trials, "sine" and "ramp", and an initial set.
std::string WithTrials() {
  return std::string(kMinimal) +
         "parameter_sets:\n"
         "  initial:\n"
         "    k_r_N_per_mm: 100\n"
         "trials:\n"
         "  - name: sine\n"
         "    role: fit\n"
         "    load: {shape: sine}\n"
         "  - name: ramp\n"
         "    role: validate\n"
         "    initial_displacement_mm: 0.25\n"
         "    load: {shape: ramp}\n";
}

std::string ParameterFileErrorOf(const std::string& text) {
  const SpecimenDescription d = ParseSpecimenYaml(WithTrials(), "s.yaml", "");
  try {
    ParseParameterSetYaml(text, "set.yaml", d);
  } catch (const SpecimenYamlError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no SpecimenYamlError for:\n" << text;
  return "";
}

TEST(ParameterSetFile, RoundTripsToWithinAnUlp) {
  const SpecimenDescription d = ParseSpecimenYaml(WithTrials(), "s.yaml", "");
  ParameterSet p;
  p.tissue.k_theta = 1093e3 / 3.0;  // not representable in few digits
  p.tissue.t_z = 0.8 / 7.0;
  p.tissue.toe_half_length = 9.22e-5;
  p.tissue.damping_ratio = 0.225;
  p.initial_displacement = 6.9e-4;
  const std::string text =
      ParameterSetToYaml("test", p, {"sine"}, {-1.0 / 3.0 * 1e-3}, "a comment\nover two lines");
  EXPECT_CONTAINS(text, "# a comment\n# over two lines\n");
  const ParameterSetFile f = ParseParameterSetYaml(text, "set.yaml", d);
  EXPECT_EQ(f.specimen, "test");
  // 17 significant digits in the file's units, times the unit factor on
  // reading: within a relative 2 ulp (one rounding each way).
  const auto a = p.tissue.ToArray(), b = f.set.tissue.ToArray();
  for (int i = 0; i < FieldElementParameters::kCount; ++i) ExpectRel(b[i], a[i], 4.5e-16);
  ExpectRel(f.set.initial_displacement, 6.9e-4, 4.5e-16);
  ASSERT_EQ(f.trial_initial_displacement.size(), 1u);
  ExpectRel(f.trial_initial_displacement.at("sine"), -1.0 / 3.0 * 1e-3, 4.5e-16);
  // iDisp per trial: the file's, else the trial's own, else the set's.
  ExpectRel(f.InitialDisplacement(d.trials[0]), -1.0 / 3.0 * 1e-3, 4.5e-16);
  ExpectRel(f.InitialDisplacement(d.trials[1]), 0.25e-3);
  TrialDescription other;
  other.name = "other";
  ExpectRel(f.InitialDisplacement(other), 6.9e-4, 4.5e-16);
}

TEST(ParameterSetFile, MissingKeysInheritFromTheSpecimensInitialSet) {
  const SpecimenDescription d = ParseSpecimenYaml(WithTrials(), "s.yaml", "");
  const ParameterSetFile f = ParseParameterSetYaml(
      "schema_version: 1\nparameters:\n  k_theta_N_per_mm: 2000\n", "set.yaml", d);
  ExpectRel(f.set.tissue.k_theta, 2e6);           // the file's
  ExpectRel(f.set.tissue.k_r, 1e5);               // the specimen's initial
  ExpectRel(f.set.tissue.k_z, 330e3);             // the thesis's initial, via initial
  ExpectRel(f.set.initial_displacement, -1e-4);   // likewise
  EXPECT_TRUE(f.specimen.empty());
  EXPECT_TRUE(f.trial_initial_displacement.empty());
}

TEST(ParameterSetFile, BadInputNamesFileLineAndKey) {
  EXPECT_CONTAINS(ParameterFileErrorOf("schema_version: 1\n"
                                       "parameters:\n"
                                       "  k_theta: 408\n"),
                  "set.yaml:3:3: key 'parameters.k_theta': unknown key (did you mean 'k_theta_N_per_mm'?)");
  EXPECT_CONTAINS(ParameterFileErrorOf("schema_version: 1\n"
                                       "specimen: test\n"),
                  "set.yaml:1:1: key 'parameters': missing required key");
  EXPECT_CONTAINS(ParameterFileErrorOf("parameters: {}\n"), "key 'schema_version': missing required key");
  EXPECT_CONTAINS(ParameterFileErrorOf("schema_version: 1\n"
                                       "parameters:\n"
                                       "  k_r_N_per_mm: -3\n"),
                  "set.yaml:3:17: key 'parameters.k_r_N_per_mm': out of range");
  EXPECT_CONTAINS(ParameterFileErrorOf("schema_version: 1\n"
                                       "parameters: {}\n"
                                       "trials:\n"
                                       "  sin:\n"
                                       "    initial_displacement_mm: 0.1\n"),
                  "set.yaml:4:3: key 'trials.sin': unknown key (did you mean 'sine'?)");
  EXPECT_CONTAINS(ParameterFileErrorOf("schema_version: 1\n"
                                       "parameters: {}\n"
                                       "trials:\n"
                                       "  sine:\n"
                                       "    initial_displacement_mm: [1]\n"),
                  "set.yaml:5:");
  EXPECT_CONTAINS(ParameterFileErrorOf("schema_version: 1\n"
                                       "parameters: {}\n"
                                       "trials:\n"
                                       "  sine: {}\n"),
                  "key 'trials.sine.initial_displacement_mm': missing required key");
  EXPECT_CONTAINS(ParameterFileErrorOf("schema_version: 1\nparameters: [1, 2]\n"),
                  "set.yaml:2:13: key 'parameters': wrong type");
}

TEST(ParameterSetFile, UnreadableFileIsAnError) {
  const SpecimenDescription d = ParseSpecimenYaml(WithTrials(), "s.yaml", "");
  EXPECT_THROW(LoadParameterSetYaml("/no/such/set.yaml", d), SpecimenYamlError);
}

}  // namespace
}  // namespace tessera
