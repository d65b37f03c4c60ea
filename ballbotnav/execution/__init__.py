"""Running a plan (paper Sec. IV-E, VII): the hybrid executor, replanning, disturbances, Monte
Carlo convergence checks and the simulation job."""
