//! The on-line phase (Sec. VI-VII): distances from control points to what the cameras see.

pub mod confirm;
pub mod control_point;
pub mod evaluate;
pub mod frame_cache;
pub mod min_pyramid;
pub mod monitored_volume;
pub mod point_cell_distance;
pub mod probes;
pub mod result;
pub mod tiles;
pub mod window;

pub use control_point::{ControlPoint, load_points_csv, parse_points_csv, validate_points};
pub use evaluate::{CellState, Confirmation, Mode, PrincipalView, Query, QueryOptions, SecondaryVerdict};
pub use monitored_volume::{MonitoredVolume, point_window, unmonitored_point};
pub use result::{PointResult, Status};
pub use window::{PixelWindow, surveillance_window, surveillance_window_printed};
