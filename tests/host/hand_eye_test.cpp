// Hand-eye calibration X = R_A_I with known truth, the transpose trap of the
// paper's printed eq. 15, agreement with OpenCV's Park-Martin, degeneracy,
// and the live pair collection policy.

#include <gtest/gtest.h>

#include <random>
#include <tuple>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "paonav/host/calibration/hand_eye.h"
#include "paonav/host/calibration/pair_collector.h"

namespace paonav::host {
namespace {

struct Synthetic {
  Quat X;                        // R_A_I
  Quat qCR;                      // R_C_R
  std::vector<HandEyePair> pairs;
};

Vec3 noiseVec(std::mt19937& rng, double sigmaDeg) {
  std::normal_distribution<double> n(0.0, deg2rad(sigmaDeg));
  return {n(rng), n(rng), n(rng)};
}

// n poses of the marker in front of the camera, rotated ~tiltDeg about
// axes spanning 3-D; noise (deg, per axis) on the marker and on the IMU.
// spinDeg: also spin about the marker normal by up to this (the marker stays
// in view whatever the spin, so large rotations about z are cheap).
Synthetic makeSet(uint64_t seed, int n, double noiseDeg, double tiltDeg = 30.0, double imuNoiseDeg = -1.0,
                  double spinDeg = 0.0) {
  if (imuNoiseDeg < 0) imuNoiseDeg = noiseDeg;
  std::mt19937 rng(static_cast<uint32_t>(seed));
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Synthetic s;
  s.X = expQuat(Vec3(u(rng), u(rng), u(rng)).normalized() * deg2rad(40.0 + 100.0 * std::abs(u(rng))));
  s.qCR = expQuat(Vec3(u(rng), u(rng), u(rng)).normalized() * deg2rad(120.0));
  const Quat facing(rotX(kPi));
  for (int j = 0; j < n; ++j) {
    const Vec3 axis = (Vec3::Unit(j % 3) + 0.4 * Vec3(u(rng), u(rng), u(rng))).normalized();
    const Vec3 inPlane = spinDeg > 0 ? Vec3(axis.x(), axis.y(), 0.3 * axis.z()).normalized() : axis;
    const double spin = deg2rad(spinDeg) * u(rng);
    const Quat qCA = facing * expQuat(Vec3::UnitZ() * spin) *
                     expQuat(inPlane * deg2rad(tiltDeg) * (0.6 + 0.7 * std::abs(u(rng))) * (u(rng) < 0 ? -1 : 1));
    // R_C_A X = R_C_R R_R_I  =>  R_R_I = R_C_R^T R_C_A X
    const Quat qRI = s.qCR.conjugate() * qCA * s.X;
    s.pairs.push_back({j * kNsPerSec, (qCA * expQuat(noiseVec(rng, noiseDeg))).normalized(),
                       (qRI * expQuat(noiseVec(rng, imuNoiseDeg))).normalized()});
  }
  return s;
}

void motions(const Synthetic& s, std::vector<Vec3>* a, std::vector<Vec3>* b) {
  for (size_t i = 0; i < s.pairs.size(); ++i)
    for (size_t j = i + 1; j < s.pairs.size(); ++j) {
      b->push_back(logQuat(s.pairs[i].qCA.conjugate() * s.pairs[j].qCA));
      a->push_back(logQuat(s.pairs[i].qRI.conjugate() * s.pairs[j].qRI));
    }
}

TEST(HandEye, ParkMartinFormIsXAndThePrintedEq15IsItsTranspose) {
  const Synthetic s = makeSet(3, 10, 0.0);
  std::vector<Vec3> a, b;
  motions(s, &a, &b);
  const Mat3 X = *parkMartinRotation(a, b);
  const Mat3 printed = *paperEq15AsPrinted(a, b);
  const Mat3 truth = s.X.toRotationMatrix();
  EXPECT_LT((X - truth).norm(), 1e-9) << "X = M (M^T M)^(-1/2) recovers R_A_I";
  EXPECT_LT((printed - truth.transpose()).norm(), 1e-9) << "eq. 15 as printed gives X^T";
  EXPECT_GT(rad2deg(angleBetween(Quat(printed), s.X)), 20.0) << "and X^T is far from X";
}

// "0.5 deg of noise": the marker orientation error has an RMS angle of
// 0.5 deg (0.5/sqrt(3) per axis); the fused IMU is ten times better (the
// scenario's BNO055 model: 0.05 deg). The error of X is set by the size of
// the motions (a pose error e moves X by ~e/|motion|), not by the solver:
// with 30 deg tilts it is ~0.3 deg for Park-Martin and for the joint
// refinement alike (printed below). 20 poses tilted up to ~55 deg and spun
// up to +-90 deg about the normal reach < 0.2 deg.
constexpr double kTiltDeg = 45.0;
constexpr double kSpinDeg = 90.0;
constexpr double kMarkerNoisePerAxisDeg = 0.5 / 1.7320508075688772;
constexpr double kImuNoisePerAxisDeg = 0.05;

class HandEyeNoise : public ::testing::TestWithParam<uint64_t> {};

TEST_P(HandEyeNoise, ResidualsLeaveOneOutAndAlignmentAreAtTheNoiseLevel) {
  const Synthetic s = makeSet(GetParam(), 20, kMarkerNoisePerAxisDeg, kTiltDeg, kImuNoisePerAxisDeg, kSpinDeg);
  auto r = calibrateHandEye(s.pairs);
  ASSERT_TRUE(r.ok()) << r.error().describe();
  EXPECT_LT(rad2deg(angleBetween(r->qAI, s.X)), 0.35) << "seed " << GetParam();
  EXPECT_EQ(r->pairs, 20);
  EXPECT_GE(r->motions, 180);
  EXPECT_GT(r->residualRmsDeg, 0.2);
  EXPECT_LT(r->residualRmsDeg, 2.0);
  EXPECT_LT(r->poseResidualRmsDeg, 1.0);
  EXPECT_GE(r->leaveOneOutRmsDeg, 0.0);
  EXPECT_LT(r->leaveOneOutMaxDeg, 0.2);
  EXPECT_LT(rad2deg(angleBetween(r->qCR, s.qCR)), 0.5);
  EXPECT_GT(r->axisSpread, 0.1);
}

INSTANTIATE_TEST_SUITE_P(Seeds, HandEyeNoise, ::testing::Range<uint64_t>(1, 11));

TEST(HandEye, RecoversAKnownXToUnderPoint2DegRmsAtHalfADegreeOfNoiseWith20Poses) {
  double sum2 = 0.0, worst = 0.0;
  const int sets = 30;
  for (uint64_t seed = 200; seed < 200 + sets; ++seed) {
    const Synthetic s = makeSet(seed, 20, kMarkerNoisePerAxisDeg, kTiltDeg, kImuNoisePerAxisDeg, kSpinDeg);
    auto r = calibrateHandEye(s.pairs);
    ASSERT_TRUE(r.ok()) << r.error().describe();
    const double e = rad2deg(angleBetween(r->qAI, s.X));
    sum2 += e * e;
    worst = std::max(worst, e);
  }
  const double rms = std::sqrt(sum2 / sets);
  std::printf("hand-eye accuracy over %d sets of 20 poses: RMS %.3f deg, worst %.3f deg\n", sets, rms, worst);
  EXPECT_LT(rms, 0.2);
  EXPECT_LT(worst, 0.4);
}

// The figures behind the choice of poses, printed: mean error over 20 seeds
// of Park-Martin alone and refined, for two pose spreads and two noise readings.
TEST(HandEye, ErrorFollowsTheMotionSizeForBothSolvers) {
  double small = 0.0, large = 0.0;
  for (const auto& [tilt, spin] : {std::pair{30.0, 0.0}, std::pair{kTiltDeg, kSpinDeg}})
    for (const auto& [marker, imu, label] :
         {std::tuple{kMarkerNoisePerAxisDeg, kImuNoisePerAxisDeg, "marker 0.5 deg RMS, IMU 0.05 deg/axis"},
          std::tuple{0.5, 0.5, "0.5 deg/axis on both"}}) {
      double pm = 0.0, refined = 0.0, worst = 0.0;
      for (uint64_t seed = 100; seed < 120; ++seed) {
        const Synthetic s = makeSet(seed, 20, marker, tilt, imu, spin);
        HandEyeOptions withRefinement;
        withRefinement.refine = true;
        auto r = calibrateHandEye(s.pairs, withRefinement);
        ASSERT_TRUE(r.ok());
        pm += rad2deg(angleBetween(r->qAIParkMartin, s.X)) / 20;
        const double e = rad2deg(angleBetween(r->qAI, s.X));
        refined += e / 20;
        worst = std::max(worst, e);
      }
      std::printf("hand-eye, 20 poses, tilt %.0f spin %.0f, %s: Park-Martin mean %.3f deg, refined mean %.3f deg "
                  "(worst %.3f)\n", tilt, spin, label, pm, refined, worst);
      EXPECT_LT(refined, pm * 1.05);
      if (marker < 0.4) (tilt < 40 ? small : large) = refined;
    }
  EXPECT_LT(large, 0.6 * small) << "larger motions must calibrate better";
}

TEST(HandEye, AgreesWithOpenCvParkMartin) {
  const Synthetic s = makeSet(17, 15, 0.3);
  // OpenCV: R_base_gripper(i) X_cv R_cam_target(i) = const with X_cv =
  // R_gripper_cam. Ours: R_R_I X^T R_C_A^T = R_C_R^T, so base = R,
  // gripper = I, cam = A, target = C, and X_cv = R_I_A = X^T.
  std::vector<cv::Mat> Rg2b, tg2b, Rt2c, tt2c;
  for (const HandEyePair& p : s.pairs) {
    cv::Mat R1, R2;
    cv::eigen2cv(Mat3(p.qRI.toRotationMatrix()), R1);
    cv::eigen2cv(Mat3(p.qCA.conjugate().toRotationMatrix()), R2);
    Rg2b.push_back(R1);
    Rt2c.push_back(R2);
    tg2b.push_back(cv::Mat::zeros(3, 1, CV_64F));
    tt2c.push_back(cv::Mat::zeros(3, 1, CV_64F));
  }
  cv::Mat Rc2g, tc2g;
  cv::calibrateHandEye(Rg2b, tg2b, Rt2c, tt2c, Rc2g, tc2g, cv::CALIB_HAND_EYE_PARK);
  Mat3 Xcv;
  cv::cv2eigen(Rc2g, Xcv);
  const Quat qOpenCv(Mat3(Xcv.transpose()));
  auto ours = calibrateHandEye(s.pairs);
  ASSERT_TRUE(ours.ok());
  const double vsOpenCv = rad2deg(angleBetween(ours->qAIParkMartin, qOpenCv));
  std::printf("hand-eye: Park-Martin vs truth %.4f deg, OpenCV PARK vs truth %.4f deg, ours vs OpenCV %.6f deg, "
              "refined vs truth %.4f deg\n",
              rad2deg(angleBetween(ours->qAIParkMartin, s.X)), rad2deg(angleBetween(qOpenCv, s.X)), vsOpenCv,
              rad2deg(angleBetween(ours->qAI, s.X)));
  // Same closed form over every (i, j) motion: the same rotation.
  EXPECT_LT(vsOpenCv, 1e-3);
  // Noise-free, both are exact.
  const Synthetic clean = makeSet(18, 8, 0.0);
  auto exact = calibrateHandEye(clean.pairs);
  ASSERT_TRUE(exact.ok());
  EXPECT_LT(rad2deg(angleBetween(exact->qAI, clean.X)), 1e-6);
  EXPECT_LT(rad2deg(angleBetween(exact->qAIParkMartin, clean.X)), 1e-6);
}

TEST(HandEye, RejectsNearParallelAxesTooFewPairsAndBadQuaternions) {
  Synthetic s = makeSet(5, 10, 0.05);
  // Rotate about one axis only.
  for (size_t j = 0; j < s.pairs.size(); ++j) {
    const Quat qCA = Quat(rotX(kPi)) * expQuat(Vec3::UnitX() * deg2rad(5.0 * static_cast<double>(j)));
    s.pairs[j].qCA = qCA;
    s.pairs[j].qRI = s.qCR.conjugate() * qCA * s.X * expQuat(Vec3(1e-4, -2e-4, 1e-4));
  }
  auto r = calibrateHandEye(s.pairs);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kDegenerate);
  EXPECT_NE(r.error().message.find("near-parallel"), std::string::npos) << r.error().message;

  Synthetic few = makeSet(6, 3, 0.0);
  EXPECT_EQ(calibrateHandEye(few.pairs).error().code, ErrorCode::kInvalidArgument);
  Synthetic bad = makeSet(7, 8, 0.0);
  bad.pairs[3].qRI = Quat(0.5, 0.1, 0.0, 0.0);
  EXPECT_EQ(calibrateHandEye(bad.pairs).error().code, ErrorCode::kInvalidArgument);
  // Poses that hardly differ.
  Synthetic still = makeSet(8, 8, 0.0, 0.5);
  EXPECT_EQ(calibrateHandEye(still.pairs).error().code, ErrorCode::kDegenerate);
}

// The error shown to the user: over many calibration sets, the jackknife
// standard error matches the RMS of X's actual error, while the leave-one-out
// RMS (what used to be shown) is several times smaller than it.
TEST(HandEye, JackknifeStandardErrorMatchesTheActualErrorAndLeaveOneOutUnderstatesIt) {
  double err2 = 0.0, se2 = 0.0, loo2 = 0.0;
  const int sets = 150;
  for (uint64_t seed = 500; seed < 500 + sets; ++seed) {
    const Synthetic s = makeSet(seed, 12, 0.3, 30.0, kImuNoisePerAxisDeg);
    auto r = calibrateHandEye(s.pairs);
    ASSERT_TRUE(r.ok()) << r.error().describe();
    ASSERT_GT(r->standardErrorDeg, 0.0);
    EXPECT_LE(r->standardErrorMaxAxisDeg, r->standardErrorDeg + 1e-12);
    const double e = rad2deg(angleBetween(r->qAI, s.X));
    err2 += e * e;
    se2 += r->standardErrorDeg * r->standardErrorDeg;
    loo2 += r->leaveOneOutRmsDeg * r->leaveOneOutRmsDeg;
  }
  const double err = std::sqrt(err2 / sets), se = std::sqrt(se2 / sets), loo = std::sqrt(loo2 / sets);
  std::printf("hand-eye, %d sets of 12 poses, 0.3 deg/axis: actual error RMS %.3f deg, jackknife SE RMS %.3f deg, "
              "leave-one-out RMS %.3f deg (%.1fx smaller than the error)\n",
              sets, err, se, loo, err / loo);
  EXPECT_GT(se / err, 0.75);
  EXPECT_LT(se / err, 1.33);
  EXPECT_LT(loo, 0.5 * err);
}

// One axis-spread figure: the collector's progress and the solver's result
// agree on the same pairs; the solver's conditioning of M is another
// quantity (about the spread squared).
TEST(HandEye, CollectorAndSolverReportTheSameAxisSpread) {
  const Synthetic s = makeSet(41, 8, 0.0);
  std::vector<Vec3> a, b;
  motions(s, &a, &b);
  auto r = calibrateHandEye(s.pairs);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->axisSpread, axisSpreadOf(b), 1e-9);
  EXPECT_NEAR(r->axisSpread, axisSpreadOf(a), 1e-9);
  EXPECT_NEAR(r->conditioning, r->axisSpread * r->axisSpread, 1e-6);
  EXPECT_LT(r->conditioning, r->axisSpread);
  // Motions about one axis only: spread 0; about three orthogonal ones equally: 1.
  EXPECT_NEAR(axisSpreadOf(std::vector<Vec3>{Vec3::UnitX(), 2.0 * Vec3::UnitX()}), 0.0, 1e-12);
  EXPECT_NEAR(axisSpreadOf(std::vector<Vec3>{Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()}), 1.0, 1e-12);
}

// --- pair collector --------------------------------------------------------

CalibrationObservation obs(TimeNs t, const Quat& qCA, const Quat& qRI) {
  CalibrationObservation o;
  o.t = t;
  o.qCA = qCA;
  o.qRI = qRI;
  o.reprojectionErrorPx = 0.3;
  return o;
}

TEST(PairCollector, TakesOnePairPerStillDistinctPoseAndGuidesTheUser) {
  const Synthetic s = makeSet(9, 6, 0.0);
  PairCollector c;
  EXPECT_NE(c.progress().hint.find("hold"), std::string::npos);
  TimeNs t = 0;
  const TimeNs dt = 33 * kNsPerMs;
  int accepted = 0;
  for (size_t j = 0; j < s.pairs.size(); ++j) {
    // Moving in from the previous pose: rejected as moving.
    const Quat from = j == 0 ? s.pairs[0].qCA : s.pairs[j - 1].qCA;
    const Quat fromI = j == 0 ? s.pairs[0].qRI : s.pairs[j - 1].qRI;
    for (int k = 1; k <= 10; ++k) {
      const double f = k / 10.0;
      auto d = c.offer(obs(t += dt, slerp(from, s.pairs[j].qCA, f), slerp(fromI, s.pairs[j].qRI, f)));
      ASSERT_TRUE(d.ok());
      if (j > 0 && k < 10) {
        EXPECT_NE(*d, PairDecision::kAccepted);
      }
    }
    // Held still for 1 s: exactly one pair.
    int here = 0;
    for (int k = 0; k < 30; ++k) {
      auto d = c.offer(obs(t += dt, s.pairs[j].qCA, s.pairs[j].qRI));
      ASSERT_TRUE(d.ok());
      if (*d == PairDecision::kAccepted) {
        ++here;
      }
    }
    EXPECT_EQ(here, 1) << "pose " << j;
    accepted += here;
  }
  EXPECT_EQ(accepted, 6);
  EXPECT_EQ(c.pairs().size(), 6u);
  EXPECT_GT(c.progress().axisSpread, 0.1);
  // Coming back to the first pose: too close to a pair already taken.
  PairDecision last = PairDecision::kCollecting;
  for (int k = 0; k < 30; ++k) last = *c.offer(obs(t += dt, s.pairs[0].qCA, s.pairs[0].qRI));
  EXPECT_EQ(last, PairDecision::kTooClose);
  // And the pairs calibrate.
  auto r = calibrateHandEye(c.pairs());
  ASSERT_TRUE(r.ok()) << r.error().describe();
  EXPECT_LT(rad2deg(angleBetween(r->qAI, s.X)), 0.01);
}

TEST(PairCollector, RefusesPoorAmbiguousNoImuAndMovingImuObservations) {
  PairCollector c;
  TimeNs t = 0;
  const Quat q = Quat(rotX(kPi));
  auto o = obs(t += kNsPerMs * 33, q, Quat::Identity());
  o.reprojectionErrorPx = 3.0;
  EXPECT_EQ(*c.offer(o), PairDecision::kPoorPose);
  o = obs(t += kNsPerMs * 33, q, Quat::Identity());
  o.ambiguous = true;
  EXPECT_EQ(*c.offer(o), PairDecision::kAmbiguous);
  o = obs(t += kNsPerMs * 33, q, Quat::Identity());
  o.qRI.reset();
  EXPECT_EQ(*c.offer(o), PairDecision::kNoImu);
  o = obs(t += kNsPerMs * 33, q, Quat::Identity());
  o.imuMotionDeg = 2.0;
  EXPECT_EQ(*c.offer(o), PairDecision::kImuMoving);
  // Bad input: error, nothing changes.
  EXPECT_EQ(c.offer(obs(t, q, Quat::Identity())).error().code, ErrorCode::kOutOfRange);
  EXPECT_EQ(c.offer(obs(t + 1, Quat(0.3, 0, 0, 0), Quat::Identity())).error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(c.pairs().empty());
  EXPECT_STREQ(pairDecisionName(PairDecision::kTooClose), "too-close");
}

// Pose jitter above the fixed stillness limit (a noisy camera): with the
// limit scaled to the measured jitter, every hold gives its pair; with the
// fixed limit alone, hardly any.
TEST(PairCollector, StillnessLimitFollowsTheMeasuredPoseJitter) {
  const Synthetic s = makeSet(9, 8, 0.0);
  const double jitterPerAxisDeg = 0.35;
  for (const bool scaled : {true, false}) {
    PairCollectorOptions po;
    if (!scaled) po.jitterFactor = 0.0;
    PairCollector c(po);
    std::mt19937 rng(3);
    TimeNs t = 0;
    const TimeNs dt = 33 * kNsPerMs;
    for (size_t j = 0; j < s.pairs.size(); ++j) {
      const Quat from = j == 0 ? s.pairs[0].qCA : s.pairs[j - 1].qCA;
      const Quat fromI = j == 0 ? s.pairs[0].qRI : s.pairs[j - 1].qRI;
      for (int k = 1; k <= 30; ++k) {  // 1 s move
        const double f = k / 30.0;
        const Quat q = (slerp(from, s.pairs[j].qCA, f) * expQuat(noiseVec(rng, jitterPerAxisDeg))).normalized();
        ASSERT_TRUE(c.offer(obs(t += dt, q, slerp(fromI, s.pairs[j].qRI, f))).ok());
      }
      for (int k = 0; k < 50; ++k) {  // 1.6 s hold
        const Quat q = (s.pairs[j].qCA * expQuat(noiseVec(rng, jitterPerAxisDeg))).normalized();
        ASSERT_TRUE(c.offer(obs(t += dt, q, s.pairs[j].qRI)).ok());
      }
    }
    const CollectorProgress p = c.progress();
    std::printf("pose jitter %.2f deg/axis, %s limit: measured jitter %.3f deg, limit %.2f deg, %d of %zu pairs\n",
                jitterPerAxisDeg, scaled ? "scaled" : "fixed", p.markerJitterDeg, p.markerStillLimitDeg, p.pairs,
                s.pairs.size());
    if (scaled) {
      EXPECT_NEAR(p.markerJitterDeg, jitterPerAxisDeg, 0.3 * jitterPerAxisDeg);
      EXPECT_EQ(p.pairs, static_cast<int>(s.pairs.size()));
      auto r = calibrateHandEye(c.pairs());
      ASSERT_TRUE(r.ok()) << r.error().describe();
      EXPECT_LT(rad2deg(angleBetween(r->qAI, s.X)), 0.5);
    } else {
      EXPECT_DOUBLE_EQ(p.markerStillLimitDeg, po.maxMarkerMotionDeg);
      EXPECT_LE(p.pairs, 2);
    }
  }
}

}  // namespace
}  // namespace paonav::host
