#pragma once
// Private: the pressing solver entry point (solver.cc).
#include <mpi.h>

#include "nanopress/fem/press.hpp"
#include "parameters.hpp"

namespace nanopress::fem {

/// Runs a scene (collective over comm). Result fields and curves are complete on rank 0.
SceneResult run_scene(const SceneParameters& params, MPI_Comm comm);

}  // namespace nanopress::fem
