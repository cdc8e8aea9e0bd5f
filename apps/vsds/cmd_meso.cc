// vsds meso tune|evaluate: tune the MESO velocity observer for the rig's encoders and compare it
// with the hand-tuned gains, the best filtered derivative and the best linear ESO.
#include <cstdio>
#include <iostream>
#include <string>

#include "apps/vsds/commands.h"
#include "common/error.h"
#include "observer/meso_file.h"
#include "observer_tuning/evaluation.h"
#include "observer_tuning/motions.h"
#include "observer_tuning/tuner.h"

namespace vsds::cli {
namespace {

using observer_tuning::EvaluationOptions;

struct RigFlags {
  double rate_hz = 10000;
  double counts_per_rev = 10000;
  double plunge_m_per_motor_rev = observer_tuning::EncoderOptions{}.plunge_m_per_motor_rev;
  double pitch_rad_per_motor_rev = observer_tuning::EncoderOptions{}.pitch_rad_per_motor_rev;
  double position_noise_counts = 0;
  double standstill_jitter_counts = EvaluationOptions{}.standstill_jitter_counts;
  double velocity_gain_correction_hz = 0;
  std::string log;
};

void AddRigFlags(CLI::App* sub, RigFlags* f) {
  sub->add_option("--rate-hz", f->rate_hz, "Loop rate in Hz")->capture_default_str();
  sub->add_option("--counts-per-rev", f->counts_per_rev,
                  "Encoder counts per motor revolution (after quadrature decoding)")
      ->capture_default_str();
  sub->add_option("--plunge-m-per-motor-rev", f->plunge_m_per_motor_rev,
                  "Plunge travel per motor revolution in m (default 0.132 m x 44/14)")
      ->capture_default_str();
  sub->add_option("--pitch-rad-per-motor-rev", f->pitch_rad_per_motor_rev,
                  "Pitch rotation per motor revolution in rad (default 2 pi: direct drive)")
      ->capture_default_str();
  sub->add_option("--position-noise-counts", f->position_noise_counts,
                  "Std of Gaussian position noise before quantization, in counts")
      ->capture_default_str();
  sub->add_option("--standstill-jitter-counts", f->standstill_jitter_counts,
                  "Std of the vibration of the encoder at rest on a count edge, in counts")
      ->capture_default_str();
  sub->add_option("--velocity-gain-correction-hz", f->velocity_gain_correction_hz,
                  "Score the velocity through the loop's gain correction at this cutoff (the "
                  "design's velocity_gain_correction_hz); 0: the raw MESO velocity")
      ->capture_default_str();
  sub->add_option("--log", f->log,
                  "Also score on a CSV log with columns t,h_m,alpha_rad,h_dot_m_s,alpha_dot_rad_s "
                  "sampled at the loop rate");
}

EvaluationOptions ToEvaluationOptions(const RigFlags& f, uint64_t seed) {
  EvaluationOptions o;
  o.rate_hz = f.rate_hz;
  o.encoder.counts_per_rev = f.counts_per_rev;
  o.encoder.plunge_m_per_motor_rev = f.plunge_m_per_motor_rev;
  o.encoder.pitch_rad_per_motor_rev = f.pitch_rad_per_motor_rev;
  o.encoder.position_noise_counts = f.position_noise_counts;
  o.standstill_jitter_counts = f.standstill_jitter_counts;
  o.velocity_gain_correction_hz = f.velocity_gain_correction_hz;
  o.seed = seed;
  std::string why;
  if (!o.IsValid(&why)) throw InputError("vsds meso: " + why);
  return o;
}

observer_tuning::EvaluationSet MakeSet(const RigFlags& f, uint64_t seed) {
  observer_tuning::EvaluationSet set(ToEvaluationOptions(f, seed));
  if (!f.log.empty()) set.AddMotion(observer_tuning::LoadMotionLog(f.log, f.rate_hz));
  return set;
}

std::string Header(const EvaluationOptions& o) {
  const Eigen::Vector2d res = o.encoder.resolution();
  char b[256];
  std::snprintf(b, sizeof b,
                "Observers at %g Hz; encoder %g counts/rev: plunge %.4g um/count, pitch %.4g "
                "urad/count; position noise %g counts; standstill jitter %g counts\n",
                o.rate_hz, o.encoder.counts_per_rev, 1e6 * res[0], 1e6 * res[1],
                o.encoder.position_noise_counts, o.standstill_jitter_counts);
  if (o.velocity_gain_correction_hz > 0) {
    return b + ("Scored: the " + observer_tuning::ScoredVelocity(o.velocity_gain_correction_hz) +
                " (every observer)\n");
  }
  return b;
}

// What `vsds meso tune` reads from its flags.
struct TuneFlags {
  RigFlags rig;
  observer_tuning::MesoTuneOptions options;
  std::string out;
  uint64_t seed = 1;
  bool no_worse_than_reference = false;
};

// The tuner's bounds on the observer (phase lag, gain error, standstill noise, decay rate, and
// the hand-tuned reference).
void AddTuneBoundFlags(CLI::App* tune, TuneFlags* f) {
  tune->add_option("--max-phase-lag-deg", f->options.max_phase_lag_deg,
                   "Bound on the velocity phase lag at 2-3 Hz")
      ->capture_default_str();
  tune->add_option("--max-gain-error-percent", f->options.max_gain_error_percent,
                   "Bound on the velocity gain error at 2-3 Hz, %")
      ->capture_default_str();
  tune->add_option("--max-standstill-noise-counts-per-s",
                   f->options.max_standstill_noise_counts_per_s,
                   "Bound on the RMS velocity at standstill, counts/s")
      ->capture_default_str();
  tune->add_option("--min-decay-rate-rad-s", f->options.min_decay_rate_rad_s,
                   "Minimum decay rate of the slowest observer pole")
      ->capture_default_str();
  tune->add_option("--min-damping-ratio", f->options.min_damping_ratio,
                   "Minimum damping ratio of every observer pole (0: no bound)")
      ->capture_default_str();
  tune->add_flag(
      "--no-worse-than-reference", f->no_worse_than_reference,
      "Require every tuning motion to score at least as well as with the source's "
      "hand-tuned gains (90/20000/80000); needs a phase-lag bound of ~4.5 deg and a decay "
      "bound of ~1 rad/s with the default encoder");
}

// The optimizer's budget and global algorithm.
void AddTuneSearchFlags(CLI::App* tune, TuneFlags* f) {
  tune->add_option("--global-evaluations", f->options.global_evaluations,
                   "Budget of the global stage")
      ->capture_default_str();
  tune->add_option("--local-evaluations", f->options.local_evaluations,
                   "Budget of the local polish")
      ->capture_default_str();
  tune->add_option("--global-algorithm", f->options.global_algorithm,
                   "Global stage: crs2 (CRS2-LM) or direct (DIRECT-L)")
      ->transform(EnumChoice(observer_tuning::kGlobalAlgorithms, observer_tuning::ToString))
      ->default_str(observer_tuning::ToString(f->options.global_algorithm));
}

// Tunes, compares with the baselines, writes vsds.meso/1 and prints both reports.
void RunTune(const TuneFlags& f) {
  observer_tuning::MesoTuneOptions o = f.options;
  o.seed = f.seed;
  o.no_worse_than_reference = f.no_worse_than_reference;
  const observer_tuning::EvaluationSet set = MakeSet(f.rig, f.seed);
  o.evaluation = set.options();
  const observer_tuning::MesoTuneSummary s = observer_tuning::TuneMeso(o, set);
  const observer_tuning::Comparison cmp = observer_tuning::CompareWithBaselines(s.params, set);
  const observer::MesoFile file = observer_tuning::TunedMesoFile(s, o, cmp);
  observer::SaveMesoFile(f.out, file);
  std::cout << s.FullReport() << "\n"
            << Header(set.options()) << cmp.Table() << "wrote " << f.out << "\n";
}

void AddMesoTune(CLI::App* meso) {
  CLI::App* tune = meso->add_subcommand(
      "tune",
      "Choose p1, p2, p3 with NLopt (global CRS2/DIRECT, then COBYLA) and write vsds.meso/1");
  auto f = std::make_shared<TuneFlags>();
  AddRigFlags(tune, &f->rig);
  AddSeedOption(tune, &f->seed, "Seed of the global stage (CRS2) and of the encoder noise");
  AddTuneBoundFlags(tune, f.get());
  AddTuneSearchFlags(tune, f.get());
  tune->add_option("--out", f->out, "Output vsds.meso/1 file")->required();
  tune->callback([f]() { RunTune(*f); });
}

// What `vsds meso evaluate` reads from its flags: a MESO file or its three gains.
struct EvaluateFlags {
  RigFlags rig;
  std::string file;
  observer::MesoParams params;
  bool json = false;
  uint64_t seed = 1;
  CLI::Option *file_option = nullptr, *p1_option = nullptr;
};

// --meso FILE, or all three of --p1 --p2 --p3 (never both).
void AddMesoGainFlags(CLI::App* eval, EvaluateFlags* f) {
  CLI::Option* fopt = eval->add_option("--meso", f->file, "vsds.meso/1 file");
  CLI::Option* p1 = eval->add_option("--p1", f->params.p1, "MESO gain p1 (1/s)");
  CLI::Option* p2 = eval->add_option("--p2", f->params.p2, "MESO gain p2 (1/s^2)");
  CLI::Option* p3 = eval->add_option("--p3", f->params.p3, "MESO gain p3 (1/s^3)");
  fopt->excludes(p1)->excludes(p2)->excludes(p3);
  p1->needs(p2)->needs(p3);
  p2->needs(p1)->needs(p3);
  p3->needs(p1)->needs(p2);
  f->file_option = fopt;
  f->p1_option = p1;
}

// Scores the given MESO against the baselines and prints the table (or JSON).
void RunEvaluate(const EvaluateFlags& f) {
  if (f.file_option->count() == 0 && f.p1_option->count() == 0) {
    throw InputError("vsds meso evaluate: give --meso FILE or --p1 --p2 --p3");
  }
  observer::MesoParams params = f.params;
  if (f.file_option->count()) params = observer::ReadMesoFile(f.file).params;
  std::string why;
  if (!params.IsValid(&why)) throw InputError("vsds meso evaluate: " + why);
  const observer_tuning::EvaluationSet set = MakeSet(f.rig, f.seed);
  const observer_tuning::Comparison cmp = observer_tuning::CompareWithBaselines(params, set);
  if (f.json) {
    Json j;
    j["rate_hz"] = set.options().rate_hz;
    j["resolution"] = {{"plunge_m_per_count", set.options().encoder.resolution()[0]},
                       {"pitch_rad_per_count", set.options().encoder.resolution()[1]}};
    const double cutoff = set.options().velocity_gain_correction_hz;
    if (cutoff > 0) {
      j["velocity_gain_correction_hz"] = cutoff;
      j["scored_velocity"] = observer_tuning::ScoredVelocity(cutoff);
    }
    j["observers"] = cmp.ToJson();
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << Header(set.options()) << cmp.Table();
  }
}

void AddMesoEvaluate(CLI::App* meso) {
  CLI::App* eval = meso->add_subcommand(
      "evaluate",
      "Compare a MESO with the hand-tuned gains, the best filtered derivative and the "
      "best linear ESO on the built-in test motions");
  auto f = std::make_shared<EvaluateFlags>();
  AddRigFlags(eval, &f->rig);
  AddMesoGainFlags(eval, f.get());
  AddSeedOption(eval, &f->seed, "Seed of the encoder noise");
  eval->add_flag("--json", f->json, "Print the comparison as JSON");
  eval->callback([f]() { RunEvaluate(*f); });
}

void AddMeso(CLI::App& app, const char* name, const char* purpose) {
  CLI::App* meso = app.add_subcommand(name, purpose);
  meso->require_subcommand(1, 1);
  AddMesoTune(meso);
  AddMesoEvaluate(meso);
}

const CommandRegistration kRegistration{"meso", &AddMeso};

}  // namespace
}  // namespace vsds::cli
