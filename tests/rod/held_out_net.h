// The held-out net of the assembly-learning tests, shared by the tests that replay the shipped
// net model on it.
#pragma once

#include <gtest/gtest.h>

#include <numbers>
#include <string>
#include <vector>

#include "rod/assembly_generators.h"
#include "rod/rod_model.h"

namespace rod {

/// 6 x 5 rods, 3 segments per cell, corners pinned (147 segments): keys inside the training
/// ranges (apps/rodsim/assembly_samples.h, NetRanges) that no training draw has exactly.
inline NetOptions HeldOutNetOptions() {
  NetOptions net;
  net.rows = 6;
  net.columns = 5;
  net.spacing = 0.1;
  net.segments_per_cell = 3;
  net.radius = 0.01;
  net.young_modulus = 3e6;
  net.pinned = NetPinning::kCorners;
  net.stretch_compliance = (net.spacing / net.segments_per_cell) /
                           (net.young_modulus * std::numbers::pi * net.radius * net.radius);
  return net;
}

/// That net under gravity (166 joints with the junctions).
inline RodModel HeldOutNet() {
  std::vector<RodDescription> rods;
  std::vector<JunctionDescription> junctions;
  GenerateNet(HeldOutNetOptions(), &rods, &junctions);
  SceneEffects effects;
  effects.gravity = Vector3(0, -9.81, 0);
  RodModel model;
  std::string error;
  EXPECT_TRUE(RodModel::Build(rods, junctions, effects, &model, &error)) << error;
  return model;
}

}  // namespace rod
