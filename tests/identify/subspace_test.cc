// Subspace initialization (PO-MOESP): the SLICOT IB01BD golden case on DaISy dryer.dat, exact
// recovery on noiseless data, and the parameterization round trips the refinement relies on.
#include "identify/subspace.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <complex>
#include <random>

#include "common/error.h"
#include "common/linear_systems.h"
#include "identify/internal/model_structure.h"
#include "identify/internal/refine.h"
#include "ingest/log.h"
#include "testing/drive_models.h"
#include "testing/test_paths.h"

namespace vsds::identify {
namespace {

// Sorted eigenvalues (by real part, then imaginary part) for comparison.
std::vector<std::complex<double>> SortedEig(const Eigen::MatrixXd& A) {
  const Eigen::VectorXcd e = Eigen::EigenSolver<Eigen::MatrixXd>(A).eigenvalues();
  std::vector<std::complex<double>> v(e.data(), e.data() + e.size());
  std::sort(v.begin(), v.end(), [](auto a, auto b) {
    return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag();
  });
  return v;
}

// DaISy dryer.dat as it is (not detrended), sample time 1: SLICOT's example runs on the raw data.
ingest::Log RawDryer() {
  ingest::LogSelection sel;
  sel.input = "1";
  sel.output = "2";
  sel.sample_time_s = 1.0;
  sel.detrend = ingest::Detrend::kNone;
  return ingest::LoadLog(testing::BenchmarkData("dryer.dat"), sel);
}

// SLICOT IB01BD example (../shared/data/benchmarks/README.md): raw dryer data (not detrended),
// 15 block rows, order 4: eig(A) = {0.4758 ± 0.2001i, 0.7455, 0.9611}, D = -0.0041.
TEST(Subspace, DryerMatchesSlicotIb01bd) {
  VSDS_REQUIRE_SHARED();
  const ingest::Log log = RawDryer();
  ASSERT_EQ(log.num_samples(), 1000);
  SubspaceOptions o;
  o.block_rows = 15;
  o.estimate_d = true;
  const SubspaceResult r = SubspaceIdentify({{&log.u, &log.y}}, 4, o);
  const auto eig = SortedEig(r.A);
  const std::vector<std::complex<double>> ref = {
      {0.4758, -0.2001}, {0.4758, 0.2001}, {0.7455, 0.0}, {0.9611, 0.0}};
  // The acceptance tolerances: SLICOT prints A to 4 decimals, Octave's n4sid (same
  // SLICOT routines) differs from the printed values by 2e-4; 5e-3 leaves room for the B/D step
  // and for rounding in a different QR, but not for a different subspace variant.
  constexpr double kEigTol = 5e-3;
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(eig[i].real(), ref[i].real(), kEigTol) << i;
    EXPECT_NEAR(eig[i].imag(), ref[i].imag(), kEigTol) << i;
  }
  // D: SLICOT's combined method takes B, D from the N4SID regression (IB01PX), our
  // BdMethod::kN4sid: within the 1e-3 of -0.0041.
  constexpr double kDTol = 1e-3;
  o.bd_method = BdMethod::kN4sid;
  const SubspaceResult rn = SubspaceIdentify({{&log.u, &log.y}}, 4, o);
  EXPECT_NEAR(rn.D(0, 0), -0.0041, kDTol);
  // The other estimators of B, D answer a different question (D is weakly determined on this
  // record, which has a transport delay): small and negative, within 2.5e-3.
  constexpr double kDLooseTol = 2.5e-3;
  for (BdMethod m : {BdMethod::kSimulation, BdMethod::kMoesp, BdMethod::kN4sidState}) {
    o.bd_method = m;
    const SubspaceResult rm = SubspaceIdentify({{&log.u, &log.y}}, 4, o);
    EXPECT_NEAR(rm.D(0, 0), -0.0041, kDLooseTol);
    EXPECT_LT(rm.D(0, 0), 0.0);
  }
}

// Noiseless data from a known discrete system: the subspace step is exact (to rounding).
TEST(Subspace, RecoversNoiselessSystemExactly) {
  Eigen::MatrixXd A(3, 3), B(3, 1), C(1, 3), D = Eigen::MatrixXd::Zero(1, 1);
  A << 0.9, 0.2, 0.0, -0.2, 0.9, 0.0, 0.0, 0.0, 0.5;
  B << 1.0, 0.5, -0.3;
  C << 0.7, -0.1, 1.2;
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  Eigen::MatrixXd u(2000, 1);
  for (int k = 0; k < u.rows(); ++k) u(k, 0) = g(rng);
  const Eigen::VectorXd x0 = Eigen::Vector3d(0.3, -1.0, 2.0);
  const Eigen::VectorXd y = SimulateDiscrete(A, B, C, D, x0, u).col(0);
  const Eigen::VectorXd uv = u.col(0);
  SubspaceOptions o;
  const SubspaceResult r = SubspaceIdentify({{&uv, &y}}, 3, o);
  const auto e = SortedEig(r.A), e0 = SortedEig(A);
  constexpr double kExactTol = 1e-8;  // rounding of a well-conditioned 3rd-order problem
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(e[i] - e0[i]), kExactTol);
  // The transfer function (Markov parameters) matches, whatever the state basis.
  Eigen::MatrixXd Ak = Eigen::MatrixXd::Identity(3, 3), Ark = Ak;
  for (int k = 0; k < 6; ++k) {
    EXPECT_NEAR((C * Ak * B)(0, 0), (r.C * Ark * r.B)(0, 0), kExactTol) << k;
    Ak = Ak * A;
    Ark = Ark * r.A;
  }
  // Its x0 reproduces the output.
  const Eigen::VectorXd yr = SimulateDiscrete(r.A, r.B, r.C, r.D, r.x0.col(0), u).col(0);
  EXPECT_LT((yr - y).norm() / y.norm(), 1e-8);
}

// The two factorizations of the Hankel matrix: the Householder QR of Hᵀ and the Cholesky factor
// of H Hᵀ accumulated over blocks of 4096 columns (never forming Hᵀ). Two records of lengths
// that are not multiples of the block (the blocks cross no record boundary, and the last block of
// each is partial) with measurement noise: both give the same model.
TEST(Subspace, StreamedGramFactorAgreesWithTheQrOfTheHankelMatrix) {
  Eigen::MatrixXd A(2, 2), B(2, 1), C(1, 2), D = Eigen::MatrixXd::Zero(1, 1);
  A << 0.95, 0.15, -0.15, 0.95;
  B << 1.0, 0.5;
  C << 0.7, -0.4;
  std::mt19937 rng(11);
  std::normal_distribution<double> g;
  std::vector<Eigen::VectorXd> us, ys;
  for (int len : {9001, 5333}) {
    Eigen::MatrixXd u(len, 1);
    for (int k = 0; k < len; ++k) u(k, 0) = g(rng);
    Eigen::VectorXd y = SimulateDiscrete(A, B, C, D, Eigen::Vector2d(0.2, -0.1), u).col(0);
    for (Eigen::Index k = 0; k < y.size(); ++k) y[k] += 0.05 * g(rng);
    us.push_back(u.col(0));
    ys.push_back(y);
  }
  SubspaceOptions qr, gram;
  qr.gram_threshold_columns = 1 << 30;
  gram.gram_threshold_columns = 1;
  const std::vector<SubspaceExperiment> ex = {{&us[0], &ys[0]}, {&us[1], &ys[1]}};
  const SubspaceResult rq = SubspaceIdentify(ex, 2, qr), rg = SubspaceIdentify(ex, 2, gram);
  ASSERT_FALSE(rq.used_gram);
  ASSERT_TRUE(rg.used_gram);
  // The Gram route squares the condition number of H (rows 40, well-excited white input: κ(H)
  // ~ 10), so the singular values and the model agree to ~κ² ε relative, far inside 1e-9.
  constexpr double kFactorTol = 1e-9;
  ASSERT_EQ(rq.singular_values.size(), rg.singular_values.size());
  for (Eigen::Index i = 0; i < rq.singular_values.size(); ++i) {
    EXPECT_NEAR(rq.singular_values[i], rg.singular_values[i], kFactorTol * rq.singular_values[0])
        << i;
  }
  const auto eq = SortedEig(rq.A), eg = SortedEig(rg.A);
  for (int i = 0; i < 2; ++i) EXPECT_LT(std::abs(eq[i] - eg[i]), kFactorTol) << i;
  Eigen::MatrixXd Aq = Eigen::MatrixXd::Identity(2, 2), Ag = Aq;
  for (int k = 0; k < 6; ++k) {
    EXPECT_NEAR((rq.C * Aq * rq.B)(0, 0), (rg.C * Ag * rg.B)(0, 0), kFactorTol) << k;
    Aq = Aq * rq.A;
    Ag = Ag * rg.A;
  }
}

// Two subspace results equal bit for bit (call: which one, for the message).
void ExpectBitForBit(const SubspaceResult& plain, const SubspaceResult& cached, int call) {
  EXPECT_EQ(plain.singular_values, cached.singular_values) << call;
  EXPECT_EQ(plain.A, cached.A) << call;
  EXPECT_EQ(plain.B, cached.B) << call;
  EXPECT_EQ(plain.C, cached.C) << call;
  EXPECT_EQ(plain.D, cached.D) << call;
  EXPECT_EQ(plain.x0, cached.x0) << call;
}

// The factor cache (the multi-start's starts share their block rows' Hankel factorization) must
// change nothing: every start of a multi-start sequence, with and without a cache, bit for bit;
// the orders share one cache too, and a cache refuses other records.
TEST(Subspace, FactorCacheGivesTheSameStartsBitForBit) {
  VSDS_REQUIRE_SHARED();
  const ingest::Log log = RawDryer();
  const std::vector<SubspaceExperiment> ex = {{&log.u, &log.y}};
  SubspaceFactorCache cache;
  int calls = 0;
  for (int order : {2, 4}) {
    for (int s : {15, 23, 9}) {
      for (AcWeighting w : {AcWeighting::kMoesp, AcWeighting::kN4sid}) {
        for (BdMethod bd : {BdMethod::kSimulation, BdMethod::kN4sid}) {
          SubspaceOptions o;
          o.block_rows = s;
          o.ac_weighting = w;
          o.bd_method = bd;
          o.estimate_d = true;
          const SubspaceResult plain = SubspaceIdentify(ex, order, o);
          const SubspaceResult cached = SubspaceIdentify(ex, order, o, &cache);
          ExpectBitForBit(plain, cached, ++calls);
        }
      }
    }
  }
  const Eigen::VectorXd other = log.y.reverse();
  SubspaceOptions o;
  o.block_rows = 15;
  EXPECT_DEATH(SubspaceIdentify({{&log.u, &other}}, 2, o, &cache), "the cache holds other records");
}

// A 2-input 2-output order-4 record (two coupled modes, white inputs from `seed`) whose second
// output row of C is scaled by c2 (1: 0.7 and 1 of its modes), with independent white noise of
// std noise[o] on output o, so that its Hankel matrix has full rank.
void TwoByTwoRecord(int samples, unsigned seed, const Eigen::Vector2d& c2,
                    const Eigen::Vector2d& noise, Eigen::MatrixXd* u, Eigen::MatrixXd* y) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  Eigen::MatrixXd A(4, 4), B(4, 2), C(2, 4);
  A << 0.9, 0.3, 0, 0, -0.3, 0.9, 0, 0, 0, 0, 0.7, 0.2, 0, 0, -0.2, 0.7;
  B << 1, 0, 0.5, 1, 0, 1, 1, -0.5;
  C << 1, 0, 0.5, 0, 0, c2[1], c2[0], 0.3 * c2[0];
  u->resize(samples, 2);
  for (Eigen::Index i = 0; i < u->size(); ++i) u->data()[i] = g(rng);
  *y = SimulateDiscrete(A, B, C, Eigen::MatrixXd::Zero(2, 2), Eigen::VectorXd::Zero(4), *u);
  for (Eigen::Index k = 0; k < y->rows(); ++k) {
    for (int o = 0; o < 2; ++o) (*y)(k, o) += noise[o] * g(rng);
  }
}

// The MIMO starts share the cache the same way (PO-MOESP and N4SID-weighted at three block-row
// counts on one 2-input 2-output record): bit for bit with and without it.
TEST(Subspace, MimoFactorCacheGivesTheSameStartsBitForBit) {
  Eigen::MatrixXd u, y;
  TwoByTwoRecord(800, 4, Eigen::Vector2d(1.0, 0.7), Eigen::Vector2d(0.05, 0.05), &u, &y);
  const std::vector<MimoExperiment> ex = {MimoExperiment(u, y)};
  SubspaceFactorCache cache;
  int calls = 0;
  for (int s : {10, 15, 6}) {
    for (AcWeighting w : {AcWeighting::kMoesp, AcWeighting::kN4sid}) {
      SubspaceOptions o;
      o.block_rows = s;
      o.ac_weighting = w;
      const SubspaceResult plain = SubspaceIdentifyMimo(ex, 4, o);
      const SubspaceResult cached = SubspaceIdentifyMimo(ex, 4, o, &cache);
      ExpectBitForBit(plain, cached, ++calls);
    }
  }
  const Eigen::MatrixXd other = y.colwise().reverse();
  SubspaceOptions o;
  o.block_rows = 10;
  EXPECT_DEATH(SubspaceIdentifyMimo({MimoExperiment(u, other)}, 4, o, &cache),
               "the cache holds other records");
}

// The recorded-units starts' factors from the scaled records' (SeedWithScaledOutputs: D·L, the
// output rows of the factor times the scale) against a fresh factorization of the records: the
// same starts to rounding. Outputs 300x apart in size, so a scale applied to the wrong rows, or
// its inverse, moves every start by far more than the tolerance.
TEST(Subspace, ScaledOutputFactorsAgreeWithAFreshFactorization) {
  Eigen::MatrixXd u, y;
  TwoByTwoRecord(900, 9, Eigen::Vector2d(300, 210), Eigen::Vector2d(0.05, 15.0), &u, &y);
  const Eigen::Vector2d sd(1.3, 380.0);  // any positive scales: y = ys · sd
  const Eigen::MatrixXd ys = y * sd.cwiseInverse().asDiagonal();
  SubspaceFactorCache scaled, seeded;
  const std::vector<MimoExperiment> exs = {MimoExperiment(u, ys)}, ex = {MimoExperiment(u, y)};
  std::vector<SubspaceOptions> specs;
  for (int s : {10, 15, 6}) {
    for (AcWeighting w : {AcWeighting::kMoesp, AcWeighting::kN4sid}) {
      SubspaceOptions o;
      o.block_rows = s;
      o.ac_weighting = w;
      specs.push_back(o);
      SubspaceIdentifyMimo(exs, 4, o, &scaled);
    }
  }
  seeded.SeedWithScaledOutputs(scaled, sd);
  // The records differ from ys·sd by a rounding per sample, and the factor's rows by a rounding
  // per entry: the starts agree to ~κ·ε of the Hankel matrix (white inputs, κ ~ 1e3 with the
  // outputs 300x apart), far inside 1e-8 relative; a wrong scale moves them by O(1).
  constexpr double kSeedTol = 1e-8;
  for (const SubspaceOptions& o : specs) {
    const SubspaceResult fresh = SubspaceIdentifyMimo(ex, 4, o);
    const SubspaceResult seed = SubspaceIdentifyMimo(ex, 4, o, &seeded);
    ASSERT_EQ(fresh.singular_values.size(), seed.singular_values.size());
    for (Eigen::Index i = 0; i < fresh.singular_values.size(); ++i) {
      EXPECT_NEAR(seed.singular_values[i], fresh.singular_values[i],
                  kSeedTol * fresh.singular_values[0])
          << o.block_rows << " " << i;
    }
    const auto ef = SortedEig(fresh.A), es = SortedEig(seed.A);
    for (int i = 0; i < 4; ++i) EXPECT_LT(std::abs(ef[i] - es[i]), kSeedTol) << o.block_rows;
    Eigen::MatrixXd Af = Eigen::MatrixXd::Identity(4, 4), As = Af;
    for (int k = 0; k < 6; ++k) {
      const Eigen::MatrixXd mf = fresh.C * Af * fresh.B, ms = seed.C * As * seed.B;
      EXPECT_LT((mf - ms).norm(), kSeedTol * mf.norm()) << o.block_rows << " " << k;
      Af = Af * fresh.A;
      As = As * seed.A;
    }
  }
}

TEST(Subspace, TooShortIsInputError) {
  const Eigen::VectorXd u = Eigen::VectorXd::Random(30), y = Eigen::VectorXd::Random(30);
  SubspaceOptions o;
  o.block_rows = 15;
  EXPECT_THROW(SubspaceIdentify({{&u, &y}}, 2, o), InputError);
}

// The parameterization reproduces a given stable model's transfer function (continuous: Schwarz
// form via the Routh array; discrete: reflection coefficients), and its ZOH matches common's.
TEST(ModelStructure, ContinuousRoundTripAndZoh) {
  StateSpaceModel m = testing::SpecPlungeDrive();  // the plunge drive of system.md section 3
  for (int order : {2}) {
    ModelStructure s;
    s.order = order;
    s.sample_time_s = 1e-4;
    bool stabilized = true;
    const Eigen::VectorXd th = ParametersFromModel(&s, m, &stabilized);
    EXPECT_FALSE(stabilized);
    const StateSpaceModel r = ModelFor(s, th);
    const auto e = SortedEig(r.A), e0 = SortedEig(m.A);
    for (int i = 0; i < 2; ++i) EXPECT_LT(std::abs(e[i] - e0[i]), 1e-9 * std::abs(e0[i]));
    EXPECT_NEAR(DcGain(r)(0, 0), DcGain(m)(0, 0), 1e-10 * std::abs(DcGain(m)(0, 0)));
    const DiscretizedModel dm = Discretize(s, th.data());
    const DiscretePair ref = DiscretizeZoh(r.A, r.B, 1e-4);
    EXPECT_LT((dm.Ad - ref.Ad).norm(), 1e-13);
    EXPECT_LT((dm.Bd - ref.Bd).norm(), 1e-13 * ref.Bd.norm() + 1e-16);
  }
}

TEST(ModelStructure, SchwarzRoundTripOrderFour) {
  // Poles -1±3j, -2, -0.5 (rad/s) with a numerator.
  StateSpaceModel m;
  m.A = Eigen::MatrixXd::Zero(4, 4);
  m.A(0, 0) = -1;
  m.A(0, 1) = 3;
  m.A(1, 0) = -3;
  m.A(1, 1) = -1;
  m.A(2, 2) = -2;
  m.A(3, 3) = -0.5;
  m.B = (Eigen::MatrixXd(4, 1) << 1, 0.5, -1, 2).finished();
  m.C = (Eigen::MatrixXd(1, 4) << 0.3, 1, 2, -0.7).finished();
  m.D = Eigen::MatrixXd::Zero(1, 1);
  ModelStructure s;
  s.order = 4;
  s.sample_time_s = 0.01;
  bool stabilized = true;
  const StateSpaceModel r = ModelFor(s, ParametersFromModel(&s, m, &stabilized));
  const auto e = SortedEig(r.A), e0 = SortedEig(m.A);
  for (int i = 0; i < 4; ++i) EXPECT_LT(std::abs(e[i] - e0[i]), 1e-8) << e[i] << " vs " << e0[i];
  Eigen::MatrixXd Ak = Eigen::MatrixXd::Identity(4, 4), Ark = Ak;
  for (int k = 0; k < 6; ++k) {
    EXPECT_NEAR((m.C * Ak * m.B)(0, 0), (r.C * Ark * r.B)(0, 0), 1e-8) << k;
    Ak = Ak * m.A;
    Ark = Ark * r.A;
  }
}

TEST(ModelStructure, DiscreteRoundTripAndStabilization) {
  StateSpaceModel m;
  m.time_domain = TimeDomain::kDiscrete;
  m.sample_time_s = 1.0;
  m.A = Eigen::MatrixXd::Zero(3, 3);
  m.A(0, 0) = 0.6;
  m.A(0, 1) = 0.5;
  m.A(1, 0) = -0.5;
  m.A(1, 1) = 0.6;
  m.A(2, 2) = -0.4;
  m.B = (Eigen::MatrixXd(3, 1) << 1, 0, 1).finished();
  m.C = (Eigen::MatrixXd(1, 3) << 1, 2, 0.5).finished();
  m.D = Eigen::MatrixXd::Zero(1, 1);
  ModelStructure s;
  s.time_domain = TimeDomain::kDiscrete;
  s.order = 3;
  bool stabilized = true;
  StateSpaceModel r = ModelFor(s, ParametersFromModel(&s, m, &stabilized));
  EXPECT_FALSE(stabilized);
  auto e = SortedEig(r.A), e0 = SortedEig(m.A);
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(e[i] - e0[i]), 1e-10);
  // An unstable pole at z = 1.25 is reflected to 0.8.
  m.A(2, 2) = 1.25;
  r = ModelFor(s, ParametersFromModel(&s, m, &stabilized));
  EXPECT_TRUE(stabilized);
  e = SortedEig(r.A);
  bool found = false;
  for (auto z : e) found |= std::abs(z - std::complex<double>(0.8, 0)) < 1e-9;
  EXPECT_TRUE(found);
  for (auto z : e) EXPECT_LT(std::abs(z), 1.0);
}

// The jets' derivatives of the ZOH discretization agree with central differences of the
// discretization itself (a small map, where finite differences are a valid independent check).
TEST(ModelStructure, DiscretizationDerivativesMatchFiniteDifferences) {
  ModelStructure s;
  s.order = 3;
  s.fit_d = true;
  s.time_scale_rad_s = 50.0;
  s.sample_time_s = 1e-3;
  Eigen::VectorXd th(7);
  th << 0.1, -0.3, 0.2, 1.0, -2.0, 0.5, 0.01;
  const DiscretizedModel dm = Discretize(s, th.data());
  constexpr double kStep = 1e-6;
  for (int k = 0; k < 7; ++k) {
    Eigen::VectorXd tp = th, tm = th;
    tp[k] += kStep;
    tm[k] -= kStep;
    const DiscretizedModel p = Discretize(s, tp.data()), m = Discretize(s, tm.data());
    const Eigen::MatrixXd fdA = (p.Ad - m.Ad) / (2 * kStep);
    const Eigen::MatrixXd fdB = (p.Bd - m.Bd) / (2 * kStep);
    // Central differences with h = 1e-6 are accurate to ~1e-9 relative on O(1) entries.
    EXPECT_LT((fdA - dm.dAd[k]).norm(), 1e-7 * (1 + dm.dAd[k].norm())) << k;
    EXPECT_LT((fdB - dm.dBd[k]).norm(), 1e-7 * (1 + dm.dBd[k].norm())) << k;
  }
}

// The refinement's sensitivity recursion (output rows from the structure's zero
// pattern, x0 columns, the fractional-delay input, the widened unstable bound) against central
// differences of SimulateStructure. Step 1e-6 on O(1) parameters: truncation ~1e-12 times the
// third derivative, rounding ~1e-10 of |y|; each column must agree to 1e-6 of its norm (a wrong
// or missing term is O(1) off). With `floor_per_output` the 1e-3 floor is raised to that times
// ‖y‖, for structures whose states differ in influence by orders of magnitude (the companion
// form at high order), where central differences' rounding of |y| dominates a tiny column.
void ExpectSensitivitiesMatch(ModelStructure s, const StateSpaceModel& truth,
                              double floor_per_output = 0.0) {
  std::mt19937 rng(23);
  std::normal_distribution<double> g;
  const int n_samples = 300;
  Eigen::VectorXd u(n_samples);
  for (int k = 0; k < n_samples; ++k) u[k] = g(rng);
  bool stabilized = false;
  Eigen::VectorXd theta = ParametersFromModel(&s, truth, &stabilized);
  ASSERT_FALSE(stabilized);
  if (s.fit_delay) theta[s.delay_param_index()] = 0.4;
  const Eigen::VectorXd x0 = Eigen::VectorXd::LinSpaced(s.order, 0.3, -0.2);
  const StructureSensitivity sens = SimulateStructureSensitivity(s, theta, x0, u);
  EXPECT_LT((sens.y - SimulateStructure(s, theta, x0, u)).norm(), 1e-12 * sens.y.norm());
  // Central differences over z = [θ; x0] against the analytic [∂y/∂θ  ∂y/∂x0].
  const Eigen::Index p = theta.size();
  Eigen::VectorXd z(p + s.order);
  z << theta, x0;
  Eigen::MatrixXd J(n_samples, z.size());
  J << sens.d_theta, sens.d_x0;
  const auto simulate = [&](const Eigen::VectorXd& v) {
    return SimulateStructure(s, v.head(p), v.tail(s.order), u);
  };
  constexpr double kStep = 1e-6;
  for (Eigen::Index k = 0; k < z.size(); ++k) {
    Eigen::VectorXd zp = z, zm = z;
    zp[k] += kStep;
    zm[k] -= kStep;
    const Eigen::VectorXd fd = (simulate(zp) - simulate(zm)) / (2 * kStep);
    const double floor = std::max(1e-3, floor_per_output * sens.y.norm());
    EXPECT_LT((fd - J.col(k)).norm(), 1e-6 * (floor + fd.norm()))
        << (k < p ? "theta " : "x0 ") << (k < p ? k : k - p);
  }
}

TEST(Refine, SensitivitiesMatchCentralDifferences) {
  StateSpaceModel d;  // discrete, order 4, with D: the companion structure's shift path
  d.time_domain = TimeDomain::kDiscrete;
  d.sample_time_s = 1.0;
  d.A = Eigen::MatrixXd::Zero(4, 4);
  d.A(0, 0) = 0.7;
  d.A(0, 1) = 0.4;
  d.A(1, 0) = -0.4;
  d.A(1, 1) = 0.7;
  d.A(2, 2) = 0.5;
  d.A(3, 3) = -0.3;
  d.B = (Eigen::MatrixXd(4, 1) << 1, 0.5, -1, 0.3).finished();
  d.C = (Eigen::MatrixXd(1, 4) << 1, -0.5, 0.8, 0.2).finished();
  d.D = (Eigen::MatrixXd(1, 1) << 0.1).finished();
  ModelStructure sd;
  sd.time_domain = TimeDomain::kDiscrete;
  sd.order = 4;
  sd.fit_d = true;
  {
    SCOPED_TRACE("discrete");
    ExpectSensitivitiesMatch(sd, d);
  }
  {
    SCOPED_TRACE("discrete, whole-sample delay, unstable bound");
    sd.delay_samples = 2;
    sd.max_pole_radius = 1.05;
    d.A(3, 3) = 1.02;
    ExpectSensitivitiesMatch(sd, d);
  }
  StateSpaceModel c = testing::SpecPlungeDrive();  // continuous, order 2, estimated fractional
                                                   // input delay (dense ZOH, Bd1)
  ModelStructure sc;
  sc.order = 2;
  sc.sample_time_s = 1e-3;
  sc.delay_samples = 1;
  sc.fit_delay = true;
  {
    SCOPED_TRACE("continuous, fitted delay");
    ExpectSensitivitiesMatch(sc, c);
  }
}

// The recursion is compiled once per order (SegmentCost::EvaluateOrder<N>, S with the row stride
// N + 1): every order against central differences, discrete with D, and continuous with a fitted
// delay (N + 1 dynamic parameters, the full stride). Real poles spread over (0.2, 0.85) (discrete)
// and −20…−160 rad/s at 1 kHz (continuous), output weights from 1 to −0.5.
TEST(Refine, SensitivitiesMatchCentralDifferencesAtEveryOrder) {
  for (int n = 1; n <= kMaxOrder; ++n) {
    StateSpaceModel d;
    d.time_domain = TimeDomain::kDiscrete;
    d.sample_time_s = 1.0;
    d.A = Eigen::VectorXd::LinSpaced(n, 0.2, 0.85).asDiagonal();
    // Unit total input weight, so that |y| stays O(1) at every order (the x0 columns of the high
    // orders are small, and central differences' rounding scales with |y|).
    d.B = Eigen::MatrixXd::Constant(n, 1, 1.0 / n);
    d.C = Eigen::RowVectorXd::LinSpaced(n, 1.0, -0.5);
    d.D = (Eigen::MatrixXd(1, 1) << 0.1).finished();
    ModelStructure sd;
    sd.time_domain = TimeDomain::kDiscrete;
    sd.order = n;
    sd.fit_d = true;
    SCOPED_TRACE("order " + std::to_string(n));
    {
      SCOPED_TRACE("discrete");
      ExpectSensitivitiesMatch(sd, d, 1.0);
    }
    if (n > 4)
      continue;  // the continuous structure's ZOH of a wider spread is stiff to differentiate
    StateSpaceModel c;
    c.A = Eigen::VectorXd::LinSpaced(n, -20.0, -160.0).asDiagonal();
    c.B = Eigen::MatrixXd::Ones(n, 1) * 30.0;
    c.C = Eigen::RowVectorXd::LinSpaced(n, 1.0, -0.5);
    c.D = Eigen::MatrixXd::Zero(1, 1);
    ModelStructure sc;
    sc.order = n;
    sc.sample_time_s = 1e-3;
    sc.delay_samples = 1;
    sc.fit_delay = true;
    {
      SCOPED_TRACE("continuous, fitted delay");
      ExpectSensitivitiesMatch(sc, c, 1.0);
    }
  }
}

// The discrete companion structure takes the shift recursion (DiscretizationSparsity::companion:
// only row 0 of the state and of its sensitivities is computed, the other rows are earlier row
// 0s). It performs the general (dense) recursion's operations in the same order, so the two must
// agree bit for bit (0.0 tolerance: any reordering of a sum shows as a last-bit difference
// somewhere in 400 samples), at every order, with and without D and with a whole-sample delay; the
// continuous structure (dense ZOH) must not be taken for a companion form.
TEST(Refine, ShiftRecursionEqualsGeneralRecursionBitForBit) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> reflection(-1.2, 1.2);
  Eigen::VectorXd u(400);
  for (Eigen::Index k = 0; k < u.size(); ++k) u[k] = g(rng);
  for (int n = 1; n <= kMaxOrder; ++n) {
    for (const int variant : {0, 1, 2}) {
      ModelStructure s;
      s.time_domain = TimeDomain::kDiscrete;
      s.order = n;
      s.fit_d = variant != 1;
      s.delay_samples = variant == 2 ? 3 : 0;
      s.max_pole_radius = variant == 2 ? 1.02 : kMaxDiscretePoleRadius;
      Eigen::VectorXd theta(s.num_params());
      for (int k = 0; k < n; ++k) theta[k] = reflection(rng);
      for (int k = n; k < s.num_params(); ++k) theta[k] = g(rng);
      Eigen::VectorXd x0(n);
      for (int i = 0; i < n; ++i) x0[i] = g(rng);
      SCOPED_TRACE("order " + std::to_string(n) + ", variant " + std::to_string(variant));
      ASSERT_TRUE(ComputeSparsity(Discretize(s, theta.data())).companion);
      const StructureSensitivity shift = SimulateStructureSensitivity(s, theta, x0, u, true);
      const StructureSensitivity general = SimulateStructureSensitivity(s, theta, x0, u, false);
      ASSERT_TRUE(general.y.allFinite() && general.d_theta.allFinite() && general.d_x0.allFinite());
      EXPECT_EQ((shift.y - general.y).cwiseAbs().maxCoeff(), 0.0);
      EXPECT_EQ((shift.d_theta - general.d_theta).cwiseAbs().maxCoeff(), 0.0);
      EXPECT_EQ((shift.d_x0 - general.d_x0).cwiseAbs().maxCoeff(), 0.0);
      EXPECT_GT(general.d_theta.norm(), 0.0);
    }
  }
  ModelStructure sc;
  sc.order = 2;
  sc.sample_time_s = 1e-3;
  bool stabilized = false;
  const Eigen::VectorXd theta = ParametersFromModel(&sc, testing::SpecPlungeDrive(), &stabilized);
  EXPECT_FALSE(ComputeSparsity(Discretize(sc, theta.data())).companion);
}

}  // namespace
}  // namespace vsds::identify
