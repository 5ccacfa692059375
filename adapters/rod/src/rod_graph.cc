// The paper's graph encoding (nodes = segments, edges = joints).
#include "rod/rod_graph.h"

#include "rod/rod_kernels.h"

namespace rod {

RodGraph EncodeRodGraph(const RodModel& model, const RodState& state) {
  RodGraph graph;
  graph.num_nodes = model.num_segments();
  graph.node_inputs.resize(graph.num_nodes, RodGraph::kNodeInputSize);
  for (const RodRange& range : model.rods()) {
    const bool first_free = !model.segments()[range.first_segment].fixed;
    const bool last_free = !model.segments()[range.first_segment + range.num_segments - 1].fixed;
    for (int i = 0; i < range.num_segments; ++i) {
      const int s = range.first_segment + i;
      const Segment& segment = model.segments()[s];
      const Quaternion q = AlignHemisphere(state.orientations[s], model.rest_pose().orientations[s]);
      Eigen::Matrix<double, RodGraph::kNodeInputSize, 1> row;
      row << state.positions[s], q.w(), q.x(), q.y(), q.z(), segment.radius, segment.density,
          segment.length,
          range.num_segments > 1 ? static_cast<double>(i) / (range.num_segments - 1) : 0.0,
          segment.fixed ? 0.0 : 1.0, first_free ? 1.0 : 0.0, last_free ? 1.0 : 0.0;
      graph.node_inputs.row(s) = row.transpose();
    }
  }
  graph.edge_inputs.resize(model.num_joints(), RodGraph::kEdgeInputSize);
  for (int j = 0; j < model.num_joints(); ++j) {
    const Joint& joint = model.joints()[j];
    graph.senders.push_back(joint.a);
    graph.receivers.push_back(joint.b);
    graph.edge_inputs.row(j) << joint.rest_darboux.transpose(), joint.young_modulus,
        joint.torsion_modulus;
  }
  return graph;
}

}  // namespace rod
