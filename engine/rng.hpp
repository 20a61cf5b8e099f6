#pragma once
// Rng: seeded, deterministic, portable random numbers for the simulated world.
// (seed) => (stream of uint64 / uniform / normal draws, bit-identical on every platform)
//
// Generator: xoshiro256** (Blackman & Vigna 2018), state seeded through splitmix64.
// Why not std::mt19937_64 + std::normal_distribution: the generator is portable, but the
// standard distributions are implementation-defined, so results would differ between
// libstdc++ and libc++. The uniform and normal transforms below are written out
// (53-bit mantissa uniform, Marsaglia polar normal with a cached spare), so the same
// seed gives the same doubles everywhere.
//
// Sub-streams: derive_seed(world_seed, a, b) mixes identifiers into a new seed with
// splitmix64, so each vehicle/sensor has its own stream and adding one vehicle never
// changes another's noise. Typical use:
//   Rng mocap(derive_seed(world_seed, stream::kMotionCapture, vehicle_key));
// where vehicle_key is stable (e.g. the order of creation, or a hash of the name).
//
// Not thread-safe: one Rng per consumer. Allocation-free. Trivially copyable.
#include <cmath>
#include <cstdint>
#include <limits>
#include <string_view>

namespace phui {

// splitmix64 step (Steele, Lea, Flood 2014): advances `state` and returns a mixed value.
inline uint64_t splitmix64(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// A new seed from a parent seed and up to two stream identifiers (order matters).
inline uint64_t derive_seed(uint64_t parent, uint64_t a, uint64_t b = 0) {
  uint64_t s = parent;
  uint64_t x = splitmix64(s);
  s = x ^ (a * 0xD1B54A32D192ED03ull);
  x = splitmix64(s);
  s = x ^ (b * 0xAEF17502108EF2D9ull);
  return splitmix64(s);
}

// FNV-1a 64-bit of a string: a stable key for named streams (e.g. a vehicle's name).
inline uint64_t stable_hash(std::string_view text) {
  uint64_t h = 0xCBF29CE484222325ull;
  for (const char c : text) {
    h ^= static_cast<uint8_t>(c);
    h *= 0x100000001B3ull;
  }
  return h;
}

// Well-known stream identifiers, so that consumers never collide by accident.
namespace stream {
inline constexpr uint64_t kMotionCapture = 1;
inline constexpr uint64_t kImu = 2;
inline constexpr uint64_t kWind = 3;
inline constexpr uint64_t kRingSensor = 4;
inline constexpr uint64_t kAvatar = 5;
inline constexpr uint64_t kDisturbance = 6;
inline constexpr uint64_t kUser = 1000;  // first id free for other consumers
}  // namespace stream

class Rng {
 public:
  using result_type = uint64_t;  // UniformRandomBitGenerator, for std algorithms if needed

  explicit Rng(uint64_t seed = 0) { reseed(seed); }

  void reseed(uint64_t seed) {
    uint64_t sm = seed;
    for (auto& w : s_) w = splitmix64(sm);
    has_spare_ = false;
    spare_ = 0.0;
  }

  static constexpr uint64_t min() { return 0; }
  static constexpr uint64_t max() { return std::numeric_limits<uint64_t>::max(); }

  // xoshiro256** next()
  uint64_t operator()() { return next_u64(); }
  uint64_t next_u64() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  // uniform in [0, 1), 53 random bits
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

  // uniform in [lo, hi)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  // true with probability p (p <= 0: never, p >= 1: always)
  bool bernoulli(double p) { return uniform() < p; }

  // standard normal N(0, 1), Marsaglia polar method (one spare cached)
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = 0.0, v = 0.0, s = 0.0;
    do {
      u = 2.0 * uniform() - 1.0;
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }

  // N(mean, sigma²); sigma <= 0 returns mean without consuming draws
  double normal(double mean, double sigma) { return sigma > 0.0 ? mean + sigma * normal() : mean; }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4] = {0, 0, 0, 0};
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace phui
