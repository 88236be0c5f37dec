// Shared helpers for the tests.
#pragma once

#include <random>
#include <vector>

#include "quatvk/context.hpp"
#include "quatvk/types.hpp"

namespace quatvk_test {

/// The shared GPU context of this test process: validation layer on, every message counted.
/// Without a usable device the test process exits with 77 (CTest: skipped, never passed).
quatvk::Context& gpu();

/// A fresh context with extra options (validation on), for chunking and staging tests.
quatvk::Context makeContext(quatvk::ContextOptions options);

/// Called by main() after the session: fails the run if any context saw a validation message.
int finish(int rc);

/// Uniformly distributed random unit quaternions (float), deterministic for a seed.
std::vector<quatvk::Quat> randomQuats(std::size_t n, unsigned seed);
std::vector<quatvk::Quatd> randomQuatsd(std::size_t n, unsigned seed);

/// Angle in radians of the rotation a^-1 b (0 if a and b are the same rotation, sign-invariant).
double rotationDistance(const quatvk::Quatd& a, const quatvk::Quatd& b);

template <class T> quatvk::Quatd toD(const quatvk::QuatT<T>& q) { return {double(q.x), double(q.y), double(q.z), double(q.w)}; }

}  // namespace quatvk_test
