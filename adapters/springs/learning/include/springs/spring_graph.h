// The springs adapter's graph encoding for a learned warm start (target springs_learning): the
// particles as nodes, the springs as edges both ways, the network's node outputs as the Newton
// correction dv. Proves that bridge::LearnedWarmStart takes a second adapter without change.
//
// Design note. Features are dimensionless or in the units of the unknown, so one network can
// serve cloths of any size and mass: a node carries its iterate velocity v^j (m/s), the velocity
// change the Newton residual asks for, r_p / m_p (m/s; the Jacobi-like guess a network can
// refine) and a pinned flag; an edge (a -> b) carries (x_b - x_a) / l0, the strain |d| / l0 - 1
// and the spring's implicit stiffness h^2 k / m_b (receiver mass), the ratio that decides how
// strongly the spring couples the two velocity updates. Pinned particles are nodes (they carry
// the boundary) but are not unknowns: Decode skips them. The state comes from the system's
// SpringStepContext; an operator that is not a springs system driven by a step cannot be
// encoded (Encode fails, the bridge falls back to zero and counts it).
#pragma once

#include <string>

#include "bridge/learned_warm_start.h"
#include "springs/spring_system.h"

namespace springs {

class SpringGraphEncoding final : public bridge::GraphEncoding {
 public:
  /// Node inputs v (3), r / m (3), pinned (1); edge inputs d / l0 (3), strain (1),
  /// h^2 k / m (1); node outputs dv (3), m/s.
  static constexpr bridge::EncodingShape kShape{7, 5, 3, 0};

  std::string Name() const override { return "springs"; }
  bool Encode(const warmstart::LinearOperator& op, const warmstart::Vector& rhs, gnn::Graph* graph,
              std::string* error) override;
  /// Writes node p's outputs into the guess block of free particle p (pinned nodes skipped).
  void Decode(const gnn::GraphOutputs& outputs, const warmstart::LinearOperator& op,
              const warmstart::Vector& rhs, warmstart::Vector* guess) override;

  /// The unknowns the decoded guess covers for a graph from Encode: 3 per node without the
  /// pinned flag (the conformance suite compares it with the system's size).
  static int NumDecodedUnknowns(const gnn::Graph& graph);
};

}  // namespace springs
