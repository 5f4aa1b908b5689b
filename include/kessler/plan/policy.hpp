#pragma once
// A trained policy for inference: the actor-critic MLP exported by `kessler train`, evaluated
// with Eigen (no LibTorch needed), and the RL planners built on it.
//
// Policy file (`.kpol`): a first line `KESSLER-POLICY 1`, a second line with the byte length of a
// JSON header, the header (observation version and size, actions, network shape, mission config
// as TOML, training provenance, payload size and FNV-1a 64 checksum), then the float32
// little-endian payload: for the policy and then the value network, each layer's weight
// (row-major, out x in) and bias; then, with observation normalisation, the mean and variance.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "kessler/plan/planner.hpp"

namespace kessler {

class PolicyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Networks. "mlp" (the paper's): logits = MLP(observation), `layers` x `hidden` tanh. "set": one
// scorer shared by every debris slot: h_j = relu(W2 relu(W1 [g; f_j] + b1) + b2) (set_hidden
// units) from the global entries g and debris j's block f_j; Visit(j), CA_Above(j), CA_Below(j)
// logits = W3 h_j + b3; Refuel logit = w_r relu(W_r [g; mean_j h_j; max_j h_j] + b_r) + c_r.
// "attn": the "set" scorer whose slots see each other: after the first layer, h1_j += W_o sum_k
// a_jk (W_v h1_k + b_v) + b_o with a_j. = softmax_k((W_q h1_j + b_q) . (W_k h1_k + b_k) / sqrt H)
// (one head, H = set_hidden). "attn2": "attn" with a second such layer (its own W_q, W_k, W_v, W_o)
// after the second layer, h2_j += W_o' sum_k a'_jk (W_v' h2_k + b_v') + b_o', before the heads.
// The value network is the MLP in every case.
// The networks that score every debris slot with shared weights ("set", "attn", "attn2").
[[nodiscard]] inline bool is_set_network(const std::string& network) {
  return network == "set" || network == "attn" || network == "attn2";
}
// The self-attention layers of a network: "attn2" 2, "attn" 1, any other 0.
[[nodiscard]] inline int attention_count(const std::string& network) {
  return network == "attn2" ? 2 : network == "attn" ? 1 : 0;
}
// Whether a set network has the attention after its first layer ("attn", "attn2").
[[nodiscard]] inline bool has_attention(const std::string& network) { return attention_count(network) > 0; }
// The policy layers of a "set" (5), "attn" (9) or "attn2" (13) network, as policy_layers() lists them:
// the set scorer's 5, then per attention its query, key, value and output (5 + 4a to 8 + 4a).
[[nodiscard]] inline std::size_t set_network_layers(const std::string& network) {
  return 5 + 4 * static_cast<std::size_t>(attention_count(network));
}
// Whether a policy file of network `file` can start a network `network`: the same network, or a
// network with fewer attention layers for one with more ("set" for "attn" or "attn2", "attn" for
// "attn2"): the missing attentions' outputs start at zero, so the network computes the same policy.
[[nodiscard]] inline bool imports_into(const std::string& file, const std::string& network) {
  return file == network || (file == "set" && has_attention(network)) ||
         (file == "attn" && network == "attn2");
}

struct PolicyInfo {
  int observation_version = OBSERVATION_VERSION;
  int obs_size = 0, n_actions = 0;
  std::string network = "mlp";
  int global_size = 0, per_debris = 0, set_hidden = 64;  // "set", "attn" and "attn2" only
  int hidden = 256, layers = 2;
  bool norm_obs = false;
  // What the value network predicts: "discounted" (PPO's gamma-discounted return; files written
  // before this field), "return" (the undiscounted rewards still to come: expert iteration) or
  // "none" (no value network in the file; such a policy cannot guide rl-mcts).
  std::string value_target = "discounted";
  std::string config_toml;  // the mission configuration (config_to_toml(c, true): no planner or [ppo] tables)
  std::int64_t trained_steps = 0;
  std::uint64_t seed = 0;
  std::string trained_with;  // command line and version
};

class MlpPolicy {
 public:
  struct Layer {
    Eigen::MatrixXf w;  // out x in
    Eigen::VectorXf b;
  };
  // A policy with the given shape and zero weights (the trainer fills them).
  MlpPolicy(const PolicyInfo& info);
  [[nodiscard]] static MlpPolicy load(const std::string& path);
  // Writes atomically (temporary file, then rename).
  void save(const std::string& path) const;

  // Throws PolicyError naming `source` when the policy cannot drive an environment of `config`:
  // another observation version, size or action count, or another mission configuration. The
  // observation's optional blocks ([env] observe_transfers, observe_lookahead) are the policy's
  // own, not part of the mission: the planners observe with observation() whatever `config` says.
  void check_compatible(const Config& config, const std::string& source) const;
  // Throws PolicyError unless env's observation (as this policy observes) and action sizes are its own.
  void check_fits(const Env& env) const;
  // The observation blocks the policy was trained with (from its recorded configuration).
  [[nodiscard]] const ObservationOptions& observation() const { return m_observation; }

  // Logits for one observation (n_actions floats) and the value estimate.
  void logits(const float* obs, float* out) const;
  // The value estimate; throws PolicyError when the policy has no value network.
  [[nodiscard]] float value(const float* obs) const;
  [[nodiscard]] bool has_value() const { return !m_vf.empty(); }

  [[nodiscard]] const PolicyInfo& info() const { return m_info; }
  // The FNV-1a 64 checksum of the whole file it was loaded from (0 for a policy not loaded): what
  // names the file in records.
  [[nodiscard]] std::uint64_t file_fnv1a64() const { return m_file_fnv1a64; }
  // "mlp": hidden layers then the head; "set": W1, W2, W3 (3 x set_hidden), W_r, w_r (the refuel head);
  // "attn": those of "set", then W_q, W_k, W_v, W_o; "attn2": those of "attn", then the second
  // attention's W_q, W_k, W_v, W_o
  std::vector<Layer>& policy_layers() { return m_pi; }
  std::vector<Layer>& value_layers() { return m_vf; }
  [[nodiscard]] const std::vector<Layer>& policy_layers() const { return m_pi; }
  [[nodiscard]] const std::vector<Layer>& value_layers() const { return m_vf; }
  [[nodiscard]] const Eigen::VectorXf& obs_mean() const { return m_mean; }
  [[nodiscard]] const Eigen::VectorXf& obs_var() const { return m_var; }
  Eigen::VectorXf& obs_mean() { return m_mean; }
  Eigen::VectorXf& obs_var() { return m_var; }
  static constexpr float OBS_CLIP = 10.0f;  // normalised observations are clipped to +-this
  static constexpr float OBS_EPS = 1e-8f;

 private:
  void normalise(const float* obs, Eigen::VectorXf& x) const;
  static float run(const std::vector<Layer>& net, Eigen::VectorXf& x, float* out);
  void set_logits(const Eigen::VectorXf& x, float* out) const;
  PolicyInfo m_info;
  ObservationOptions m_observation;
  std::vector<Layer> m_pi, m_vf;
  Eigen::VectorXf m_mean, m_var;
  std::uint64_t m_file_fnv1a64 = 0;
  bool m_set = false, m_attn = false, m_attn2 = false;  // the network, read once from m_info.network
};

// Which actions an RL planner decides among (the rest of a mode is decided by another planner).
enum class RlRole {
  all,       // RL-RL: every valid action (it may re-plan to another target while a hazard is pending)
  sequence,  // Visit and Refuel
  ca,        // CA_Above / CA_Below
};

// Plays the policy's most likely valid action of its role (or samples from the masked softmax).
class RlPlanner : public Planner {
 public:
  RlPlanner(std::shared_ptr<const MlpPolicy> policy, RlRole role, bool sample = false);
  // "rl" (every action), "rl-sequence" (Visit and Refuel) or "rl-ca" (detours): the role it plays.
  [[nodiscard]] std::string name() const override;
  void begin_episode(std::uint64_t seed) override { m_rng.reseed(seed); }
  [[nodiscard]] int choose(const Env& env) override;
  // The network's logits at the state of its last choose.
  [[nodiscard]] const std::vector<float>& last_logits() const { return m_logits; }

 private:
  std::shared_ptr<const MlpPolicy> m_policy;
  RlRole m_role;
  bool m_sample;
  Rng m_rng{0};
  std::vector<float> m_obs, m_logits;
};

}  // namespace kessler
