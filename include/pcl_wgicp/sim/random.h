/*
 * pcl_wgicp — counter-based random numbers for the simulator.
 *
 * Every random draw is a hash of integers (seed, frame, beam, column, stream), so a
 * result does not depend on the order of evaluation or on the number of threads, and
 * is the same on every platform (integer arithmetic and IEEE doubles only).
 */
#pragma once

#include <cmath>
#include <cstdint>

namespace pcl_wgicp
{
namespace sim
{

/** \brief SplitMix64's finaliser: a bijective 64-bit mix. */
inline std::uint64_t
mix(std::uint64_t z)
{
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/** \brief The top 53 bits of z as a double in the open interval (0, 1). */
inline double
toUniform(std::uint64_t z)
{
  return (static_cast<double>(z >> 11) + 0.5) * 0x1.0p-53;
}

/** \brief Sequential generator for the scene layout. */
class LayoutRandom
{
public:
  explicit LayoutRandom(std::uint64_t seed) : state_(mix(seed ^ 0x5CE4Eull)) {}

  /** \brief Uniform in (0, 1). */
  double uniform()
  {
    state_ = mix(state_);
    return toUniform(state_);
  }

  /** \brief Uniform in (a, b). */
  double uniform(double a, double b)
  {
    return a + (b - a) * uniform();
  }

  /** \brief True with probability p. */
  bool chance(double p)
  {
    return uniform() < p;
  }

private:
  std::uint64_t state_;
};

/** \brief Random numbers for one ray: a hash of (seed, frame, beam, column, stream). */
struct RayRandom {
  /** \brief The ray's key (seed, frame, beam and column hashed together). */
  std::uint64_t key;

  /** \brief Uniform in (0, 1), one independent value per stream. */
  double uniform(std::uint64_t stream) const
  {
    return toUniform(mix(key ^ mix(stream + 0x1234567ull)));
  }

  /** \brief Standard normal (Box–Muller over streams 2·stream and 2·stream + 1). */
  double gaussian(std::uint64_t stream) const
  {
    const double u1 = uniform(2 * stream), u2 = uniform(2 * stream + 1);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }
};

} // namespace sim
} // namespace pcl_wgicp
