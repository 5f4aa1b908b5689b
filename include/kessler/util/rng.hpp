#pragma once
// Small, fast, value-type random generator (xoshiro256**, Blackman & Vigna 2018) seeded by
// SplitMix64. Its output is fully specified here, so the same seed gives the same stream on every
// platform and compiler (std:: distributions do not promise that).

#include <cmath>
#include <cstdint>

namespace kessler {

inline std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Mixes a seed with a stream tag, so that related seeds give unrelated streams.
inline std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t tag) {
  std::uint64_t x = seed ^ (tag * 0xd1342543de82ef95ULL);
  splitmix64(x);
  return splitmix64(x);
}

// The tag of every derived random stream, in one list so that no two uses share one. A stream
// with an index (a trial, an attempt, a generation) uses tag + index.
enum class Stream : std::uint64_t {
  scenario = 0x5CE7A210,      // a scenario's debris sample and epoch (scenario seed)
  default_hazard = 0x4A2A4D,  // the hazard seed reset(seed) uses when none is given
  hazard_draw = 0x20E,        // + attempt: draw number `attempt` of one Visit (env hazard streams)
  test_hazard = 0x7E57,       // + trial: the test set's hazard seeds (scenario seed of the case)
  planner = 0x91A7,           // a planner's own randomness in an episode (hazard seed)
  ca_planner = 0xCA,          // a mode's CA planner, from the mode's seed
  trainer_sampler = 0x9907,   // the trainer's action sampler (run seed)
  trainer_envs = 0xE11,       // + generation: the trainer's environment seeds (run seed)
  cloning = 0xBC,             // behaviour-cloning demonstrations (run seed)
  search = 0x5EA5C4,          // a search planner's simulations (planner seed)
  expert = 0xE7E7000,         // + round: expert iteration's self-play episodes (run seed)
  label_hazard = 0x1A8E1000,  // + steps: hazard streams valuing a cloning label (hazard seed)
};

inline std::uint64_t derive_seed(std::uint64_t seed, Stream stream, std::uint64_t index = 0) {
  return derive_seed(seed, static_cast<std::uint64_t>(stream) + index);
}

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0) { reseed(seed); }
  void reseed(std::uint64_t seed) {
    std::uint64_t x = seed;
    for (auto& w : m_s) w = splitmix64(x);
  }
  std::uint64_t next() {
    const std::uint64_t result = rotl(m_s[1] * 5, 7) * 9;
    const std::uint64_t t = m_s[1] << 17;
    m_s[2] ^= m_s[0];
    m_s[3] ^= m_s[1];
    m_s[1] ^= m_s[2];
    m_s[0] ^= m_s[3];
    m_s[2] ^= t;
    m_s[3] = rotl(m_s[3], 45);
    return result;
  }
  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n) (Lemire's multiply-shift; negligible bias for small n).
  std::uint64_t below(std::uint64_t n) {
    return static_cast<std::uint64_t>((static_cast<unsigned __int128>(next()) * n) >> 64);
  }
  // Standard normal by Box-Muller (one value per call, deterministic).
  double normal() {
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  // The raw generator state (checkpoints save and restore it).
  void get_state(std::uint64_t out[4]) const {
    for (int k = 0; k < 4; ++k) out[k] = m_s[k];
  }
  void set_state(const std::uint64_t in[4]) {
    for (int k = 0; k < 4; ++k) m_s[k] = in[k];
  }
  bool operator==(const Rng& o) const {
    for (int k = 0; k < 4; ++k)
      if (m_s[k] != o.m_s[k]) return false;
    return true;
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t m_s[4];
};

}  // namespace kessler
