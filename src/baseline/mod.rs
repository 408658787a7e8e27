//! What a user would pick instead of the depth grid, fed the same frames: a Cartesian voxel grid
//! with ray-cast free space (paper Fig. 2a, OctoMap-style) and a point cloud in a k-d tree
//! (PCL-style, blind to occlusion). Used by [`crate::bench`] and checked in `tests/baseline.rs`.

pub mod kdtree;
pub mod nearest;
pub mod parallel;
pub mod voxel;

pub use kdtree::{PointCloud, PointCloudTree};
pub use nearest::Nearest;
pub use voxel::{VoxelGrid, VoxelState};
