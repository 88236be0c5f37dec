// The first-order covariance of a rigid fit (AlignResult::covariance, see quatvk/align.hpp), from
// the sums the fit already has. Internal: not installed.
#pragma once

#include <cstddef>
#include <cstdint>

#include "quatvk/align.hpp"
#include "solve/finish.hpp"

namespace quatvk::solve {

/// Set (internally, never returned) by the callers of the finish on a result whose covariance slots
/// hold the weight-normalised information (prepareCovariance) and wait for the final rmsd
/// (finishCovariance).
inline constexpr std::uint32_t kAlignCovariancePending = 1u << 30;

/// Stores in r.covariance what the covariance needs from the sums s (r: the fit finishAlign made
/// of them): K = (tr(B) I - sym(B)) / W with B = s S^T R^T the centred cross moment of the
/// destination points and the fitted points, and bbar - t (finishAlign and finishAlignGroups call it;
/// the caller sets kAlignCovariancePending once it holds such a result). Non-finite or weightless
/// sums: NaN.
void prepareCovariance(const HornSums& s, AlignResult& r);
/// Where kAlignCovariancePending is set: the covariance of the fit with n points from the stored
/// information and r.rmsd (final), or NaN (kAlignNoCovariance where no other flag says why);
/// clears the bit. A result without the bit is left alone (already finished).
void finishCovariance(AlignResult& r, std::size_t n);
/// Scales a finished covariance for coordinates scaled by k (the translation's rows and columns
/// by k).
void scaleCovariance(AlignResult& r, double k);

}  // namespace quatvk::solve
