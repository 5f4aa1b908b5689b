// kessler train, and the learning figures of kessler bench (builds with LibTorch only).
#ifdef KESSLER_WITH_TORCH
#include <fmt/core.h>

#include <chrono>
#include <filesystem>

#include <unistd.h>

#include "bench_registry.hpp"
#include "commands.hpp"
#include "kessler/learn/trainer.hpp"
#include "kessler/util/dist.hpp"

namespace kessler::cli {

namespace {

struct RegisterBench {
  RegisterBench() {
    bench_sections().push_back([](nlohmann::ordered_json& j, bool quick) {
      // Short real training runs on 2 threads: the paper's network (2 x 256 tanh MLP, 10 epochs)
      // and the configuration the bundled policy was trained with (models/train.toml).
      namespace fs = std::filesystem;
      auto measure = [&](const TrainConfig& c, const std::string& prefix) {
        const fs::path dir = fs::temp_directory_path() / fmt::format("kessler-bench-train-{}", ::getpid());
        fs::remove_all(dir);
        TrainConfig cc = c;
        cc.ppo.eval_every = 0;
        cc.ppo.checkpoint_every = 1000000;
        learn::TrainOptions o;
        o.out_dir = dir.string();
        o.total_steps = static_cast<std::int64_t>(cc.ppo.n_steps) * (quick ? 3 : 8);
        o.threads = 2;
        o.progress = false;
        learn::Trainer t(cc, o);
        (void)t.step_update();  // warm-up (first allocations), not timed
        const auto s = t.run();
        const double total = s.env_s + s.inference_s + s.update_s;
        j[prefix + "steps_per_s"] = s.sps;
        j[prefix + "env_fraction"] = s.env_s / total;
        j[prefix + "inference_fraction"] = s.inference_s / total;
        j[prefix + "update_fraction"] = s.update_s / total;
        fs::remove_all(dir);
      };
      measure(TrainConfig{}, "ppo_");
      const std::string bundled = data_path("../models/train.toml");
      if (fs::exists(bundled)) measure(load_train_config(bundled), "ppo_bundled_");
      j["ppo_peak_rss_mib"] = learn::peak_rss_kib() / 1024.0;
    });
  }
} g_register_bench;
}  // namespace

void add_train(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "train", "Train the masked PPO policy (MODEL.md section 9) on the vector environment");
  struct Args {
    ConfigOptions config;
    learn::TrainOptions train;
    bool quiet = false;
  };
  auto a = std::make_shared<Args>();
  auto& copt = a->config;
  auto& opt = a->train;
  copt.add(sub);
  sub->add_option("--steps", opt.total_steps,
                  "PPO environment steps in total (over all environments) [default: 10000000, or 0 with "
                  "[expert] rounds: expert iteration alone]")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--out", opt.out_dir,
                  "Run folder: config.toml, checkpoint.kckpt, progress.csv, validation.csv, policy.kpol")
      ->capture_default_str();
  sub->add_option("--seed", opt.seed, "Seed of the network initialisation, sampling and training scenarios")
      ->capture_default_str()
      ->check(seed_validator());
  sub->add_option("--threads", opt.threads, "Threads for the environments and LibTorch")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  sub->add_flag("--resume", opt.resume,
                "Continue the run in --out from its checkpoint (with its config.toml) up to --steps");
  sub->add_flag("--quiet", a->quiet, "No progress bar");
  registry().push_back(
      {sub, [a] {
         const auto& copt = a->config;
         auto& opt = a->train;
         const bool quiet = a->quiet;
         if (opt.resume && !copt.file.empty() && dist::is_root())
           fmt::print(stderr,
                      "kessler train: --resume uses the run's own config.toml; --config {} is ignored\n",
                      copt.file);
         opt.progress = !quiet;
         opt.command_line = command_line();
         const auto t0 = std::chrono::steady_clock::now();
         learn::Trainer t(opt.resume ? TrainConfig{} : copt.resolve_training(), opt);
         const auto s = t.run();
         if (!dist::is_root()) return 0;  // the root reports for every rank
         const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
         const double total = std::max(1e-9, s.env_s + s.inference_s + s.update_s);
         fmt::print(
             "trained to {} steps ({} updates this session) in {:.1f} s: {:.0f} steps/s; time in env "
             "{:.0f}%, inference {:.0f}%, update {:.0f}%; "
             "peak memory {:.0f} MiB\n",
             s.steps, s.updates, wall, s.sps, 100 * s.env_s / total, 100 * s.inference_s / total,
             100 * s.update_s / total, s.peak_rss_kib / 1024.0);
         if (s.ranks > 1)
           fmt::print(
               "data-parallel on {} MPI ranks x {} threads; every rank ends with the same weights "
               "(FNV-1a {:016x})\n",
               s.ranks, opt.threads, s.weights_checksum);
         if (s.expert_rounds > 0)
           fmt::print("expert iteration: {} rounds in {:.1f} s (expert.csv)\n", s.expert_rounds, s.expert_s);
         if (s.last_validation >= 0)
           fmt::print("validation (rl-rl, {} scenarios): {:.2f} debris visited\n", t.config().ppo.eval_cases,
                      s.last_validation);
         fmt::print("wrote {}/checkpoint.kckpt, policy.kpol, progress.csv, validation.csv\n", opt.out_dir);
         return 0;
       }});
}

}  // namespace kessler::cli
#endif
