#pragma once
// The measurement noise left in a trial's residuals, estimated from the
// residuals alone, whatever the model's misfit: a fit's misfit is a slow
// curve (the 0.2 Hz sine's scale), the noise is fast (up to the filter's
// 10 Hz), and k-th differences keep the noise and drop the curve. Each
// order scales a component of frequency f by 2 sin(pi f dt): 0.0126 for
// 0.2 Hz and 0.62 for 10 Hz at 100 Hz, so third differences leave a misfit
// of amplitude a as 2e-6 a against the noise's 0.1 sigma.
//
// Law: for noise e of standard deviation sigma that passed the data's
// zero-phase filter (white before it; impulse response h), the k-th
// difference D^k e has standard deviation sigma G_k, G_k^2 = sum (D^k h)^2
// / sum h^2 (G_3^2 = 20 without a filter). sigma is estimated as the robust
// standard deviation of D^3 r (1.4826 x its median absolute deviation, so
// the few kinks a contact switch leaves do not count) over G_3. Units:
// those of r.
//
// Measured (14L noise-only twin, surviving noise 0.00204 mm): see
// docs/benchmarks.md.
#include <vector>

#include "io/butterworth_filter.h"

namespace tessera {

// G_k of the law above for FiltFilt(filter) (an empty filter: none).
double DifferencedNoiseGain(const FilterCoefficients& filter, int order);

// The noise's standard deviation in r[0..n), NAN when n < 10.
// filter: the zero-phase filter the data went through (empty b: none).
double EstimateNoiseFloor(const double* r, int n, const FilterCoefficients& filter);

}  // namespace tessera
