#include <ceres/jet.h>
#include <ceres/rotation.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "mimic/core/geometry.h"

namespace mimic {
namespace {

using Jet = ceres::Jet<double, 3>;

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d RandomUnitVector(std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  } while (v.norm() < 1e-3);
  return v.normalized();
}

Eigen::Vector3d RandomVector(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> uniform(-scale, scale);
  return {uniform(rng), uniform(rng), uniform(rng)};
}

// A rotation vector with angle in (0, pi), away from pi where w and -w meet.
Eigen::Vector3d RandomRotationVector(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(0.0, kPi - 1e-3);
  return RandomUnitVector(rng) * angle(rng);
}

// The rotation vector as Jets, seeded so that .v holds d/dw.
Vector3<Jet> SeededJets(const Eigen::Vector3d& w) {
  return {Jet(w.x(), 0), Jet(w.y(), 1), Jet(w.z(), 2)};
}

Eigen::Matrix3d Derivative(const Vector3<Jet>& value) {
  Eigen::Matrix3d d;
  for (int i = 0; i < 3; ++i) d.row(i) = value[i].v.transpose();
  return d;
}

TEST(GeometryTest, HatIsTheCrossProduct) {
  std::mt19937 rng(1);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d a = RandomVector(rng, 2.0), b = RandomVector(rng, 2.0);
    EXPECT_LT((Hat(a) * b - a.cross(b)).norm(), 1e-14);
  }
}

TEST(GeometryTest, RotationFromVectorAgreesWithEigenAngleAxis) {
  std::mt19937 rng(2);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d w = RandomRotationVector(rng);
    const Eigen::Matrix3d expected = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    EXPECT_LT((RotationFromVector(w) - expected).norm(), 1e-14) << w.transpose();
  }
  // Beyond pi too: the formula does not care.
  const Eigen::Vector3d w(0.0, 4.0, -3.0);
  EXPECT_LT((RotationFromVector(w) - Eigen::AngleAxisd(5.0, w / 5.0).toRotationMatrix()).norm(),
            1e-14);
}

TEST(GeometryTest, RotationFromVectorIsARotation) {
  std::mt19937 rng(3);
  for (int i = 0; i < 200; ++i) {
    // Include the Taylor branch (angle^2 <= 1e-12).
    const double scale = (i % 4 == 0) ? 1e-7 : 1.0;
    const Eigen::Vector3d w = RandomRotationVector(rng) * scale;
    const Eigen::Matrix3d r = RotationFromVector(w);
    EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 1e-14);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-14);
  }
  EXPECT_EQ(RotationFromVector(Eigen::Vector3d::Zero().eval()), Eigen::Matrix3d::Identity());
}

TEST(GeometryTest, RotatePointMatchesMatrix) {
  std::mt19937 rng(4);
  const Eigen::Vector3d w = RandomRotationVector(rng), p = RandomVector(rng, 1.0);
  EXPECT_LT((RotatePoint(w, p) - RotationFromVector(w) * p).norm(), 1e-15);
}

TEST(GeometryTest, RotationVectorRoundTrip) {
  std::mt19937 rng(5);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d w = RandomRotationVector(rng);
    EXPECT_LT((RotationVectorFromMatrix(RotationFromVector(w)) - w).norm(), 1e-12) << w.transpose();
  }
}

TEST(GeometryTest, RotationVectorRoundTripTinyAngles) {
  std::mt19937 rng(6);
  for (const double angle : {1e-9, 1e-12, 1e-6, 1e-4}) {
    for (int i = 0; i < 20; ++i) {
      const Eigen::Vector3d w = RandomUnitVector(rng) * angle;
      const Eigen::Vector3d back = RotationVectorFromMatrix(RotationFromVector(w));
      // Relative: at these angles the vector is what the matrix's
      // off-diagonal holds, and that keeps full precision.
      EXPECT_LT((back - w).norm(), 1e-12 * angle) << angle << " " << w.transpose();
    }
  }
  EXPECT_EQ(RotationVectorFromMatrix(Eigen::Matrix3d::Identity()), Eigen::Vector3d::Zero());
}

TEST(GeometryTest, RotationVectorRoundTripNearPi) {
  std::mt19937 rng(7);
  for (const double gap : {1e-2, 1e-5, 1e-8, 1e-10}) {
    for (int i = 0; i < 20; ++i) {
      const Eigen::Vector3d w = RandomUnitVector(rng) * (kPi - gap);
      const Eigen::Vector3d back = RotationVectorFromMatrix(RotationFromVector(w));
      EXPECT_LT((back - w).norm(), 1e-12) << gap << " " << w.transpose();
    }
  }
}

TEST(GeometryTest, RotationVectorAtPiGivesAnAngleOfPi) {
  // At exactly pi, w and -w are the same rotation: either is right.
  std::mt19937 rng(8);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d axis = RandomUnitVector(rng);
    const Eigen::Matrix3d r = Eigen::AngleAxisd(kPi, axis).toRotationMatrix();
    const Eigen::Vector3d back = RotationVectorFromMatrix(r);
    EXPECT_NEAR(back.norm(), kPi, 1e-12);
    EXPECT_LT((RotationFromVector(back) - r).norm(), 1e-12);
  }
}

TEST(GeometryTest, JetDerivativeAtIdentityIsMinusHat) {
  std::mt19937 rng(9);
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector3d p = RandomVector(rng, 2.0);
    const Vector3<Jet> rotated =
        RotationFromVector(SeededJets(Eigen::Vector3d::Zero())) * p.cast<Jet>();
    // d(w x p)/dw = -p x = -Hat(p).
    EXPECT_LT((Derivative(rotated) + Hat(p)).norm(), 1e-15);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(rotated[k].a, p[k]);
  }
}

TEST(GeometryTest, JetDerivativeAgreesWithCeres) {
  std::mt19937 rng(10);
  for (int i = 0; i < 100; ++i) {
    // Also either side of RotationFromVector's switch to Taylor at 1e-6.
    const Eigen::Vector3d w = (i % 10 == 0)   ? RandomUnitVector(rng) * 1e-8
                              : (i % 10 == 1) ? RandomUnitVector(rng) * 1.5e-6
                                              : RandomRotationVector(rng);
    const Eigen::Vector3d p = RandomVector(rng, 2.0);
    const Vector3<Jet> jw = SeededJets(w);
    const Vector3<Jet> jp = p.cast<Jet>();
    const Vector3<Jet> ours = RotatePoint(jw, jp);
    Vector3<Jet> theirs;
    ceres::AngleAxisRotatePoint(jw.data(), jp.data(), theirs.data());
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(ours[k].a, theirs[k].a, 1e-14);
    // Near zero Ceres keeps only R p = p + w x p, whose derivative is off by
    // O(|w| |p|); ours keeps the second-order term.
    const double tolerance = 1e-12 + (w.norm() < 1e-6 ? 2 * w.norm() * p.norm() : 0.0);
    EXPECT_LT((Derivative(ours) - Derivative(theirs)).norm(), tolerance) << w.transpose();
  }
}

TEST(GeometryTest, JetDerivativeAgreesWithNumericDifference) {
  std::mt19937 rng(11);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d w = RandomRotationVector(rng), p = RandomVector(rng, 2.0);
    const Eigen::Matrix3d analytic = Derivative(RotatePoint(SeededJets(w), p.cast<Jet>().eval()));
    const double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d dw = Eigen::Vector3d::Unit(k) * h;
      const Eigen::Vector3d numeric =
          (RotatePoint((w + dw).eval(), p) - RotatePoint((w - dw).eval(), p)) / (2 * h);
      EXPECT_LT((analytic.col(k) - numeric).norm(), 1e-8);
    }
  }
}

TEST(GeometryTest, RigidCompositionAndInverse) {
  std::mt19937 rng(12);
  for (int i = 0; i < 50; ++i) {
    const Rigid3d a_from_b = Rigid3d::FromVectors(RandomRotationVector(rng), RandomVector(rng, 3));
    const Rigid3d b_from_c = Rigid3d::FromVectors(RandomRotationVector(rng), RandomVector(rng, 3));
    const Eigen::Vector3d x = RandomVector(rng, 2.0);
    EXPECT_LT(((a_from_b * b_from_c) * x - a_from_b * (b_from_c * x)).norm(), 1e-13);
    EXPECT_LT((a_from_b.Inverse() * (a_from_b * x) - x).norm(), 1e-13);
    const Rigid3d identity = a_from_b * a_from_b.Inverse();
    EXPECT_LT((identity.rotation - Eigen::Matrix3d::Identity()).norm(), 1e-14);
    EXPECT_LT(identity.translation.norm(), 1e-14);
  }
}

TEST(GeometryTest, RigidRotationVector) {
  const Eigen::Vector3d w(0.3, -0.2, 0.5);
  EXPECT_LT((Rigid3d::FromVectors(w, Eigen::Vector3d::Zero()).RotationVector() - w).norm(), 1e-14);
  const Rigid3d identity;
  EXPECT_EQ(identity.rotation, Eigen::Matrix3d::Identity());
  EXPECT_EQ(identity.translation, Eigen::Vector3d::Zero());
}

TEST(GeometryTest, LinkMotionTransformAgreesWithApplyLinkMotion) {
  std::mt19937 rng(13);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d w = RandomRotationVector(rng), t = RandomVector(rng, 0.5);
    const Eigen::Vector3d c = RandomVector(rng, 2.0) + Eigen::Vector3d(0, 0, 3);
    const Rigid3d new_from_old = LinkMotionTransform(w, t, c);
    for (int j = 0; j < 5; ++j) {
      const Eigen::Vector3d p = RandomVector(rng, 2.0) + Eigen::Vector3d(0, 0, 3);
      EXPECT_LT((new_from_old * p - ApplyLinkMotion(w, t, c, p)).norm(), 1e-13);
    }
  }
}

TEST(GeometryTest, LinkMotionMovesCentreByTranslationOnly) {
  std::mt19937 rng(14);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d w = RandomRotationVector(rng), t = RandomVector(rng, 0.5);
    const Eigen::Vector3d c = RandomVector(rng, 2.0);
    EXPECT_LT((ApplyLinkMotion(w, t, c, c) - (c + t)).norm(), 1e-15);
    EXPECT_LT((LinkMotionTransform(w, t, c) * c - (c + t)).norm(), 1e-14);
    // The rotation part is dR itself: directions turn by R(dR).
    EXPECT_LT((LinkMotionTransform(w, t, c).rotation - RotationFromVector(w)).norm(), 1e-15);
  }
}

TEST(GeometryTest, ApplyLinkMotionPassesJets) {
  // The estimator differentiates the seed motion; check d/d(dT) = I and
  // d/d(dR) at zero = -Hat(P - C).
  const Eigen::Vector3d c(0.1, -0.2, 2.0), p(0.4, 0.3, 2.5);
  const Vector3<Jet> zero = Vector3<Jet>::Zero();
  const Vector3<Jet> by_rotation = ApplyLinkMotion(SeededJets(Eigen::Vector3d::Zero()), zero,
                                                   c.cast<Jet>().eval(), p.cast<Jet>().eval());
  EXPECT_LT((Derivative(by_rotation) + Hat(Eigen::Vector3d(p - c))).norm(), 1e-15);
  const Vector3<Jet> by_translation = ApplyLinkMotion(zero, SeededJets(Eigen::Vector3d::Zero()),
                                                      c.cast<Jet>().eval(), p.cast<Jet>().eval());
  EXPECT_LT((Derivative(by_translation) - Eigen::Matrix3d::Identity()).norm(), 1e-15);
}

TEST(GeometryTest, AllFinite) {
  EXPECT_TRUE(AllFinite(Eigen::Vector3d(1, 2, 3)));
  EXPECT_FALSE(AllFinite(Eigen::Vector3d(1, std::nan(""), 3)));
  EXPECT_FALSE(AllFinite(Eigen::Vector3d(1, 2, INFINITY)));
}

}  // namespace
}  // namespace mimic
