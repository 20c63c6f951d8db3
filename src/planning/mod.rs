//! Receding-horizon trajectory planner (42).
