#pragma once
// Units. Tessera computes in SI throughout: metre, kilogram, second, newton,
// radian (docs/notation.md). The thesis's units (mm, N/mm, N*mm/deg, g) appear
// only in YAML and CSV files; the loaders in io/ convert with these factors
// and nothing else converts.

#include <cmath>

namespace tessera::units {

inline constexpr double kPi = 3.14159265358979323846;

inline constexpr double kMetrePerMillimetre = 1e-3;          // m/mm
inline constexpr double kKilogramPerGram = 1e-3;             // kg/g
inline constexpr double kRadianPerDegree = kPi / 180.0;      // rad/deg
// Translational stiffness: 1 N/mm = 1000 N/m.
inline constexpr double kNewtonPerMetrePerNewtonPerMillimetre = 1e3;
// Rotational stiffness: 1 N*mm/deg = 1e-3 N*m / (pi/180 rad) = 0.0572958 N*m/rad.
inline constexpr double kNewtonMetrePerRadianPerNewtonMillimetrePerDegree =
    1e-3 / kRadianPerDegree;
// Damping: 1 N*s/mm = 1000 N*s/m.
inline constexpr double kNewtonSecondPerMetrePerNewtonSecondPerMillimetre = 1e3;
// Density: 1 g/mm^3 = 1e6 kg/m^3.
inline constexpr double kKilogramPerCubicMetrePerGramPerCubicMillimetre = 1e6;

inline constexpr double MmToM(double mm) { return mm * kMetrePerMillimetre; }
// Eq. 4's stiffness k of k d^e between N/mm^e (the files' unit) and N/m^e:
// k [N/m^e] = k [N/mm^e] / (1e-3 m/mm)^e.
inline double ContactStiffnessFromNPerMmPow(double k, double exponent) {
  return k * std::pow(kMetrePerMillimetre, -exponent);
}
inline double ContactStiffnessToNPerMmPow(double k, double exponent) {
  return k * std::pow(kMetrePerMillimetre, exponent);
}
inline constexpr double MToMm(double m) { return m / kMetrePerMillimetre; }
inline constexpr double DegToRad(double deg) { return deg * kRadianPerDegree; }
inline constexpr double RadToDeg(double rad) { return rad / kRadianPerDegree; }

}  // namespace tessera::units
