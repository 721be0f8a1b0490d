// Internal: the backends' factories (mpc/src/ipopt_solver.cpp, mpc/src/nlopt_solver.cpp).
#pragma once

#include <memory>

#include "vcm/mpc/solver.hpp"

namespace vcm::mpc {

std::unique_ptr<MpcSolver> make_ipopt_solver(const Ocp& ocp, const SolverOptions& options);
std::unique_ptr<MpcSolver> make_nlopt_solver(const Ocp& ocp, const SolverOptions& options);

}  // namespace vcm::mpc
