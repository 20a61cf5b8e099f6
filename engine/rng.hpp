#pragma once
// Rng: seeded, deterministic, portable random numbers for the simulated world.
// (seed) => (stream of uint64 / uniform / normal draws, bit-identical on every platform)
//
// Generator: xoshiro256** (Blackman & Vigna 2018), state seeded through splitmix64.
// Why not std::mt19937_64 + std::normal_distribution: the generator is portable, but the
// standard distributions are implementation-defined, so results would differ between
// libstdc++ and libc++. The uniform and normal transforms below are written out
// (53-bit mantissa uniform; normal: the ziggurat of Marsaglia & Tsang 2000 with 256
// layers, its table built once from std::exp/std::log/std::sqrt), so the same seed gives
// the same doubles everywhere the C library's exp and log are correctly rounded (glibc's).
// The ziggurat takes one 64-bit draw per normal in 98.8 % of the draws (layer index,
// sign and a 53-bit uniform from disjoint bits), against a log, a sqrt and a division per
// pair for the polar method: the simulated IMU draws 6 normals per sample (and 6 more at
// each step of its bias random walks).
//
// Sub-streams: derive_seed(world_seed, a, b) mixes identifiers into a new seed with
// splitmix64, so each vehicle/sensor has its own stream and adding one vehicle never
// changes another's noise. Typical use:
//   Rng mocap(derive_seed(world_seed, stream::kMotionCapture, vehicle_key));
// where vehicle_key is stable (e.g. the order of creation, or a hash of the name).
//
// Not thread-safe: one Rng per consumer. Allocation-free. Trivially copyable.
#include <bit>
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
  }

  static constexpr uint64_t min() { return 0; }
  static constexpr uint64_t max() { return std::numeric_limits<uint64_t>::max(); }

  // xoshiro256** next()
  uint64_t operator()() { return next_u64(); }
  uint64_t next_u64() { return xoshiro_next(s_[0], s_[1], s_[2], s_[3]); }

  // uniform in [0, 1), 53 random bits
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

  // uniform in [lo, hi)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  // true with probability p (p <= 0: never, p >= 1: always)
  bool bernoulli(double p) { return uniform() < p; }

  // standard normal N(0, 1): ziggurat, 256 layers of equal area (see the header). The
  // common case is inline and branch-free but for the one test; the sign is bit 8 of the
  // draw, set into the sign bit (a `bit ? -1 : 1` factor compiles to a branch that is
  // mispredicted half the time: 3x slower).
  double normal() {
    const uint64_t u = next_u64();
    int i;
    double x;
    if (in_core(u, x, i)) [[likely]] return with_sign(x, u);
    return normal_outside_core(u, x, i);
  }

  // out[0..n) = n successive normal() draws (the same numbers, in the same order), with the
  // generator's state kept in registers between the draws of the common case
  void fill_normal(double* out, int n) {
    uint64_t s0 = s_[0], s1 = s_[1], s2 = s_[2], s3 = s_[3];
    for (int k = 0; k < n; ++k) {
      const uint64_t u = xoshiro_next(s0, s1, s2, s3);
      int i;
      double x;
      if (in_core(u, x, i)) [[likely]] {
        out[k] = with_sign(x, u);
        continue;
      }
      s_[0] = s0, s_[1] = s1, s_[2] = s2, s_[3] = s3;
      out[k] = normal_outside_core(u, x, i);
      s0 = s_[0], s1 = s_[1], s2 = s_[2], s3 = s_[3];
    }
    s_[0] = s0, s_[1] = s1, s_[2] = s2, s_[3] = s3;
  }

  // N(mean, sigma²); sigma <= 0 returns mean without consuming draws
  double normal(double mean, double sigma) { return sigma > 0.0 ? mean + sigma * normal() : mean; }

 private:
  // Layer i (0..255) has width x[i] and spans the heights f[i] .. f[i+1] of
  // f(x) = exp(−x²/2); layer 0 is the base strip plus the tail beyond x[1] = R; x[256] = 0.
  struct Ziggurat {
    static constexpr double kR = 3.6541528853610088;   // start of the tail
    static constexpr double kV = 4.92867323399e-3;     // area of every layer
    double x[257];
    double f[257];
    // what the common case reads of layer i, on one 16-byte pair: its width scaled by
    // 2⁻⁵³ (exact: a power of two), so that (u >> 11)·width_53 is the same double as
    // (u >> 11)·2⁻⁵³·x[i], and the next layer's width
    struct Core {
      double width_53;
      double next_width;
    };
    Core core[256];
    Ziggurat() {
      auto fx = [](double v) { return std::exp(-0.5 * v * v); };
      x[0] = kV / fx(kR);
      x[1] = kR;
      for (int i = 2; i < 256; ++i) x[i] = std::sqrt(-2.0 * std::log(kV / x[i - 1] + fx(x[i - 1])));
      x[256] = 0.0;
      for (int i = 0; i < 257; ++i) f[i] = fx(x[i]);
      for (int i = 0; i < 256; ++i) core[i] = Core{x[i] * 0x1.0p-53, x[i + 1]};
    }
  };
  static const Ziggurat& ziggurat() {
    static const Ziggurat z;
    return z;
  }

  // xoshiro256** next() on a state held by the caller
  static uint64_t xoshiro_next(uint64_t& s0, uint64_t& s1, uint64_t& s2, uint64_t& s3) {
    const uint64_t result = rotl(s1 * 5, 7) * 9;
    const uint64_t t = s1 << 17;
    s2 ^= s0;
    s3 ^= s1;
    s1 ^= s2;
    s0 ^= s3;
    s2 ^= t;
    s3 = rotl(s3, 45);
    return result;
  }

  // (draw u) => layer i (bits 0-7) and x = a 53-bit uniform (bits 11-63) times its width;
  // true when x lies inside the layer's core (98.8 % of the draws)
  bool in_core(uint64_t u, double& x, int& i) const {
    i = static_cast<int>(u & 0xFF);
    const Ziggurat::Core& layer = zig_->core[i];
    x = static_cast<double>(u >> 11) * layer.width_53;
    return x < layer.next_width;
  }

  // x ≥ 0 with the sign of bit 8 of the draw u: −x when set
  static double with_sign(double x, uint64_t u) {
    return std::bit_cast<double>(std::bit_cast<uint64_t>(x) ^ ((u & 0x100) << 55));
  }

  // The 1.2 % of draws that fall outside their layer's core (x from draw u in layer i):
  // the tail beyond R (layer 0) or the wedge under the curve, else new draws.
  [[gnu::noinline]] double normal_outside_core(uint64_t u, double x, int i) {
    const Ziggurat& z = *zig_;
    for (;;) {
      if (i == 0) {  // the tail beyond R
        double a = 0.0, b = 0.0;
        do {
          a = -std::log(1.0 - uniform()) / Ziggurat::kR;
          b = -std::log(1.0 - uniform());
        } while (2.0 * b < a * a);
        return with_sign(Ziggurat::kR + a, u);
      }
      // the wedge between the layer's rectangle and the curve
      if (z.f[i] + uniform() * (z.f[i + 1] - z.f[i]) < std::exp(-0.5 * x * x)) return with_sign(x, u);
      u = next_u64();
      if (in_core(u, x, i)) return with_sign(x, u);
    }
  }

  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4] = {0, 0, 0, 0};
  const Ziggurat* zig_ = &ziggurat();  // held: no guard check of the function-local static per draw
};

}  // namespace phui
