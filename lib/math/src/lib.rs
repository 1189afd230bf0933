//! imutraj-math: numerics shared by several stages: rotations and quaternion helpers (`rot`),
//! exact and streaming medians (`median`), Butterworth design and zero-phase filtering
//! (`filter`). Depends only on the I/O core (for errors and spill files).

pub mod filter;
pub mod median;
pub mod rot;
