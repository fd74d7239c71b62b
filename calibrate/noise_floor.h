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
// A model's curve can itself have fast features that the data's filter
// removed from the data: the v-block rig resamples its steps h to the
// 100 Hz samples linearly, a kink every h (a periodic chord error of about
// a h^2 / 8 at most, a the curve's acceleration). At h = 20 ms (an
// alternating error of a h^2 / 16) D^3 of a noise-free 0.2 Hz sine so
// resampled is 1.1e-4-2.2e-4 mm (robust SD; the four modelled sines at
// their thesis sets), against 2.7e-4 mm for the
// surviving noise's: left in the residual, it raised the estimate by up
// to 19 % (the 14L noise-only twin's sine at its fit's end: 1.16 against
// 0.97 x the stated noise; docs/benchmarks.md, session 12). The two-curve
// form below therefore passes the simulated curve through the data's
// filter first and estimates from F(simulated) - measured, whose slow part
// is that of simulated - measured (F passes 0.2 Hz with gain 1 - 2e-7)
// and whose fast part is the data's noise alone (the chord error is
// periodic in h: at 20 ms an alternating series at the Nyquist frequency,
// where F's gain is 0; at 40 ms (--time-step 0.04) its fundamental is 25 Hz,
// where the 10 Hz filter's gain is 1 / (1 + 2.5^4) = 0.025).
// What is left is the estimator's scatter: at the noise-only twins'
// truths, D^3's spread over the residual's RMS is 0.113-0.154 across the
// 14 trials (0.129-0.149 on the sines) against G_3 = 0.136, so one
// trial's estimate can be 17 % below to 13 % above its realized noise.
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

// The noise's standard deviation in measured[0..n) against a model's
// simulated[0..n) (same samples, same units): EstimateNoiseFloor of
// FiltFilt(filter, simulated) - measured (no filter: simulated - measured).
// NAN when n < 10.
double EstimateNoiseFloor(const double* simulated, const double* measured, int n,
                          const FilterCoefficients& filter);

// Several trials' noise floors pooled over their samples: sqrt(sum n_i
// sigma_i^2 / sum n_i) over the trials whose sigma_i is finite; NAN when
// none is. samples and floors are parallel (the same size).
double PoolNoiseFloors(const std::vector<int>& samples, const std::vector<double>& floors);

// The residuals' autocorrelation factor: 1 + 2 sum_{k=1..K} (1 - k/(K+1))
// rho_k, K = kAutocorrelationMaxLag (a Bartlett window), rho_k the lag-k
// autocorrelation of the series r[offsets[i] .. offsets[i] + counts[i]),
// each demeaned on its own, their autocovariances pooled; at least 1. The
// factor by which a least-squares estimate's variance from autocorrelated
// residuals exceeds the one computed as if they were independent (the fit's
// covariance scale, the effect screen's amplitude error). offsets and
// counts are parallel (else, or for a negative one, std::invalid_argument).
// NaN when a residual is not finite. The window ends at lag K, so the
// factor is at most 1 + K = 21 and underestimates correlations longer
// than K samples (an AR(1) series with phi = 0.8: 7.1 against its 9).
constexpr int kAutocorrelationMaxLag = 20;
double ResidualAutocorrelationFactor(const double* r, const std::vector<int>& offsets,
                                     const std::vector<int>& counts);

}  // namespace tessera
