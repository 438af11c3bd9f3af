//! CL-RRT (being written).
