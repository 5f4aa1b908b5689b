#pragma once
// Masked PPO (MODEL.md section 9) with LibTorch: the actor-critic network, the masked categorical
// distribution, GAE with truncation bootstrapping and the clipped PPO loss. The trainer is in
// trainer.hpp. Only this library links LibTorch.

#include <torch/torch.h>

#include <cstdint>
#include <memory>

#include "kessler/learn/config.hpp"
#include "kessler/plan/policy.hpp"

namespace kessler::learn {

// Separate policy and value networks. The value network is an MLP (`layers` x `hidden` tanh); the
// policy is the same MLP (network "mlp", the paper's), the shared per-debris scorer ("set") or
// that scorer with one self-attention layer over the debris ("attn") or two ("attn2"), as described
// at PolicyInfo.
struct ActorCriticImpl : torch::nn::Module {
  ActorCriticImpl(const PolicyInfo& shape, bool ortho_init);
  // logits [B, n_actions] (unmasked) and values [B]
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& obs);
  torch::Tensor value(const torch::Tensor& obs);
  torch::Tensor policy_logits(const torch::Tensor& obs);
  torch::nn::Sequential pi{nullptr}, vf{nullptr};
  torch::nn::Linear s1{nullptr}, s1f{nullptr}, s2{nullptr}, s3{nullptr}, sr1{nullptr}, sr{nullptr};  // "set"
  torch::nn::Linear aq{nullptr}, ak{nullptr}, av{nullptr}, ao{nullptr};  // "attn": query, key, value, output
  torch::nn::Linear aq2{nullptr}, ak2{nullptr}, av2{nullptr}, ao2{nullptr};  // "attn2": the second attention
  PolicyInfo shape;
};
TORCH_MODULE(ActorCritic);

// The network shape for a configuration (observation layout from a probe environment).
[[nodiscard]] PolicyInfo network_shape(const TrainConfig& config,
                                       std::shared_ptr<const Catalogue> catalogue = nullptr);
// Copies the network's weights into an inference policy of the same shape.
void export_weights(ActorCritic& net, MlpPolicy& out);
// The inverse: the network's weights from a policy of the same shape (the value network too when
// the policy has one); throws PolicyError naming `source` and the first layer that differs. A
// "set" policy also fills an "attn" or "attn2" network of its size, and an "attn" policy an
// "attn2" network: the output layer of each attention the file lacks is set to zero, so the
// network computes the same policy and the attention is learned from there. A "set" or "attn"
// policy also fills a network with a larger set_hidden (function-preserving widening: the file's
// units first, the new units' outgoing weights zero); a smaller one is refused, and an "attn2"
// policy does not widen.
void import_weights(const MlpPolicy& policy, ActorCritic& net, const std::string& source);

// Masked categorical: invalid logits are set to -inf before the softmax. mask is bool [B, A].
[[nodiscard]] torch::Tensor masked_log_softmax(const torch::Tensor& logits, const torch::Tensor& mask);
// Entropy over the valid actions only (masked entries contribute 0, not 0 * -inf).
[[nodiscard]] torch::Tensor masked_entropy(const torch::Tensor& log_probs, const torch::Tensor& mask);
// Samples one action per row from masked probabilities [B, A] (float, CPU) with the given
// generator; an action of probability 0 is never drawn.
void sample_actions(const torch::Tensor& probs, Rng& rng, int* out);

// Generalised advantage estimation over a rollout of T steps x N environments (row t*N + i).
// next_values[t*N+i] is V of the state after step t: the next observation's value, or for a
// truncated episode the value of its final observation (bootstrapping); it is ignored where the
// episode terminated. The recursion stops at every episode end (terminated or truncated).
void compute_gae(int T, int N, const float* rewards, const float* values, const float* next_values,
                 const std::uint8_t* terminated, const std::uint8_t* truncated, double gamma, double lambda,
                 float* advantages, float* returns);

struct PpoLoss {
  torch::Tensor total, policy, value, entropy;  // scalars; total = policy + vf_coef value - ent_coef entropy
  double approx_kl = 0.0, clipfrac = 0.0;       // diagnostics (no gradient)
};
// (adv - mean) / (std + 1e-8) with the mean and the (n - 1) standard deviation over every MPI
// rank's share of a minibatch (sums reduced over the ranks); in one process exactly what ppo_loss
// does with norm_adv.
[[nodiscard]] torch::Tensor normalise_advantages_over_ranks(const torch::Tensor& adv);
// The clipped surrogate on a minibatch: new/old log-probabilities of the taken actions, advantages
// (normalised here when norm_adv), new values, returns and per-sample entropies. The value loss
// is the mean squared error to the returns.
[[nodiscard]] PpoLoss ppo_loss(const torch::Tensor& new_logp, const torch::Tensor& old_logp,
                               torch::Tensor adv, const torch::Tensor& new_values,
                               const torch::Tensor& returns, const torch::Tensor& entropy,
                               const PpoConfig& c);

// Running mean and variance of observations (parallel Welford / Chan et al. update).
struct RunningStat {
  std::vector<double> mean, var;
  double count = 1e-4;
  void init(int n) {
    mean.assign(n, 0.0);
    var.assign(n, 1.0);
    count = 1e-4;
  }
  void update(const float* x, int rows, int cols);
  // (x - mean) / sqrt(var + eps), clipped like MlpPolicy.
  void normalise(const float* x, float* out, int rows, int cols) const;
};

}  // namespace kessler::learn
