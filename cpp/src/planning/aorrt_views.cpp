// AO-RRT's views: the best plan as a result, and the tree's arrays (planning/aorrt.hpp).
#include <algorithm>

#include "aorrt_worker.hpp"
#include "riskplan/planning/aorrt.hpp"

namespace riskplan::planning {

// ---- results ---------------------------------------------------------------------------------------------------

AoRrtResult AoRrtPlanner::result() const { return snapshot(false); }

AoRrtResult AoRrtPlanner::snapshot(bool cancelled) const {
  AoRrtResult result;
  result.stats = stats_;
  result.stats.nodes = static_cast<std::int64_t>(nodes_.size());
  result.timings = timings_;
  result.trace = trace_;
  result.growth = growth_;
  result.threads = threads();
  result.has_solution = best_node_ >= 0;
  result.status = cancelled             ? PlanStatus::kCancelled
                  : result.has_solution ? PlanStatus::kSolved
                                        : PlanStatus::kNoSolution;
  if (result.has_solution) {
    result.cost = c_best_;
    extractPath(best_node_, result);
  } else {
    result.states = problem_.start.transpose();
    result.dense.resize(1, 6);
    result.dense << 0.0, problem_.start.transpose();
  }
  return result;
}

std::vector<int> AoRrtPlanner::chainTo(int node) const {
  std::vector<int> chain;
  for (int i = node; i >= 0; i = nodes_[i].parent) chain.push_back(i);
  std::reverse(chain.begin(), chain.end());
  return chain;
}

void AoRrtPlanner::extractPath(int goal_node, AoRrtResult& out) const {
  const std::vector<int> chain = chainTo(goal_node);
  const int K = static_cast<int>(chain.size()) - 1;
  out.states.resize(K + 1, 5);
  out.controls.resize(K, 2);
  out.substeps.resize(K);
  out.durations.resize(K);
  out.edge_cvar.resize(K);
  out.edge_cost.resize(K);
  const double dt = problem_.model.params().dt;
  int total = 0;
  for (int k = 0; k < K; ++k) total += nodes_[chain[k + 1]].edge.substeps;
  out.dense.resize(total + 1, 6);
  out.states.row(0) = nodes_[chain[0]].x.transpose();
  out.dense.row(0) << 0.0, nodes_[chain[0]].x.transpose();
  int row = 0;
  for (int k = 0; k < K; ++k) {
    const Node& nd = nodes_[chain[k + 1]];
    out.states.row(k + 1) = nd.x.transpose();
    out.controls.row(k) = nd.edge.u.transpose();
    out.substeps[k] = nd.edge.substeps;
    out.durations[k] = nd.edge.substeps * dt;
    out.edge_cvar[k] = nd.edge.cvar;
    out.edge_cost[k] = nd.edge.cost;
    // dense substeps: re-simulate the nominal reference (deterministic, same arithmetic as planning)
    State x = out.states.row(k).transpose();
    for (int i = 1; i <= nd.edge.substeps; ++i) {
      x = problem_.model.step(x, nd.edge.u, dynamics::Disturbance::Zero());
      ++row;
      out.dense.row(row) << out.dense(row - 1, 0) + dt, x.transpose();
    }
  }
  out.nominal_risk = nominalRisk(*problem_.field, out.dense.middleCols<2>(1));
}

Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> AoRrtPlanner::treeNodes() const {
  Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> out(nodes_.size(), 6);
  for (std::size_t i = 0; i < nodes_.size(); ++i) out.row(i) << nodes_[i].x.transpose(), nodes_[i].cost;
  return out;
}

Eigen::VectorXi AoRrtPlanner::treeParents() const {
  Eigen::VectorXi out(nodes_.size());
  for (std::size_t i = 0; i < nodes_.size(); ++i) out[i] = nodes_[i].parent;
  return out;
}

Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> AoRrtPlanner::treeControls() const {
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> out(nodes_.size(), 2);
  for (std::size_t i = 0; i < nodes_.size(); ++i) out.row(i) = nodes_[i].edge.u.transpose();
  return out;
}

Eigen::VectorXi AoRrtPlanner::treeSubsteps() const {
  Eigen::VectorXi out(nodes_.size());
  for (std::size_t i = 0; i < nodes_.size(); ++i) out[i] = nodes_[i].edge.substeps;
  return out;
}

Eigen::VectorXd AoRrtPlanner::treeEdgeCosts() const {
  Eigen::VectorXd out(nodes_.size());
  for (std::size_t i = 0; i < nodes_.size(); ++i) out[i] = nodes_[i].edge.cost;
  return out;
}

}  // namespace riskplan::planning
