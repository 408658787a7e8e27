use std::path::Path;
use std::sync::Arc;

use depthgrid::engine::{Backend, Target};
use depthgrid::frame::{Frame, RobotShadow};
use depthgrid::map::DepthGridMap;
use depthgrid::query::{ControlPoint, QueryOptions, Status};
use depthgrid::rig::Rig;

fn main() -> Result<(), depthgrid::Error> {
    // Off line: the rig and its depth grid map (or DepthGridMap::load of a saved one).
    let rig = Rig::load(Path::new("assets/bundled/rig.toml"))?;
    let map = Arc::new(DepthGridMap::build(&rig, &mut |_fraction_done| {}));

    // The engine: on a hardware GPU if there is one, else on the CPU; the reason says which.
    let choice = Target::choose(Backend::Auto)?;
    eprintln!("{}", choice.reason);
    let mut engine = choice.target.engine(map)?;

    // Per camera frame: depth in metres straight from the drivers (0/NaN/inf = invalid), and
    // the robot's own depth rendered from its model (0 = no robot there).
    let frame = Frame::load_dir(&rig, Path::new("assets/bundled/frame"))?;
    engine.new_frame(&frame, RobotShadow::Thickness { metres: 0.15 })?;

    // As often as the controller likes: control points in the world frame (metres).
    let points = [ControlPoint { id: "tool".into(), position: glam::DVec3::new(-0.6, -0.2, 0.33), rho: 0.4 }];
    let results = engine.evaluate(&points, &QueryOptions::default())?;
    for (point, r) in points.iter().zip(&results) {
        match r.status {
            Status::Clear => println!("{}: nothing within {} m", point.id, point.rho),
            _ => println!(
                "{}: {:.3} m ({:?}), {} cells, mean direction {}",
                point.id, r.distance, r.status, r.count, r.direction
            ),
        }
    }
    assert!(results[0].distance <= 0.4);
    Ok(())
}
