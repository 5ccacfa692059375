// The springs graph encoding (see springs/spring_graph.h).
#include "springs/spring_graph.h"

namespace springs {

bool SpringGraphEncoding::Encode(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                                 gnn::Graph* graph, std::string* error) {
  const SpringStepContext* context = SpringContextOf(op);
  if (context == nullptr) {
    *error = "springs encoding: the operator is not a springs system driven by a step";
    return false;
  }
  const SpringModel& model = *context->model;
  if (rhs.size() != 3 * model.num_free_particles()) {
    *error = "springs encoding: rhs has " + std::to_string(rhs.size()) + " entries, the model " +
             std::to_string(3 * model.num_free_particles()) + " unknowns";
    return false;
  }
  const Eigen::VectorXd& x = *context->positions;
  const Eigen::VectorXd& v = *context->velocities;
  const int n = model.num_particles();
  graph->node_features.resize(kShape.node_inputs, n);
  for (int i = 0; i < n; ++i) {
    const int p = model.free_index(i);
    const double mass = model.particles()[i].mass;
    for (int k = 0; k < 3; ++k) {
      graph->node_features(k, i) = static_cast<float>(v[3 * i + k]);
      graph->node_features(3 + k, i) = p < 0 ? 0.0f : static_cast<float>(rhs[3 * p + k] / mass);
    }
    graph->node_features(6, i) = p < 0 ? 1.0f : 0.0f;
  }
  const int m = 2 * model.num_springs();
  graph->edge_features.resize(kShape.edge_inputs, m);
  graph->senders.resize(m);
  graph->receivers.resize(m);
  const double h2 = context->time_step_in_seconds * context->time_step_in_seconds;
  for (int s = 0; s < model.num_springs(); ++s) {
    const Spring& spring = model.springs()[s];
    const Vector3 d = x.segment<3>(3 * spring.b) - x.segment<3>(3 * spring.a);
    const double strain = d.norm() / spring.rest_length - 1.0;
    // Edge 2s runs a -> b, edge 2s + 1 b -> a: the direction flips, the rest does not.
    for (int side = 0; side < 2; ++side) {
      const int e = 2 * s + side;
      const int sender = side == 0 ? spring.a : spring.b;
      const int receiver = side == 0 ? spring.b : spring.a;
      const Vector3 relative = (side == 0 ? d : Vector3(-d)) / spring.rest_length;
      for (int k = 0; k < 3; ++k) graph->edge_features(k, e) = static_cast<float>(relative[k]);
      graph->edge_features(3, e) = static_cast<float>(strain);
      graph->edge_features(4, e) =
          static_cast<float>(h2 * spring.stiffness / model.particles()[receiver].mass);
      graph->senders[e] = sender;
      graph->receivers[e] = receiver;
    }
  }
  return true;
}

void SpringGraphEncoding::Decode(const gnn::GraphOutputs& outputs,
                                 const warmstart::LinearOperator& op, const warmstart::Vector&,
                                 warmstart::Vector* guess) {
  const SpringStepContext* context = SpringContextOf(op);
  if (context == nullptr) return;  // Encode failed first; the guess stays zero
  const SpringModel& model = *context->model;
  for (int p = 0; p < model.num_free_particles(); ++p) {
    const int i = model.free_particles()[p];
    for (int k = 0; k < 3; ++k) (*guess)[3 * p + k] = outputs.node(k, i);
  }
}

int SpringGraphEncoding::NumDecodedUnknowns(const gnn::Graph& graph) {
  int count = 0;
  for (int i = 0; i < graph.num_nodes(); ++i) count += graph.node_features(6, i) == 0.0f ? 3 : 0;
  return count;
}

}  // namespace springs
