use std::path::Path;
use std::sync::Arc;

use depthgrid::engine::{Backend, Target};
use depthgrid::frame::{Frame, RobotShadow};
use depthgrid::map::DepthGridMap;
use depthgrid::query::{ControlPoint, QueryOptions, Status};
use depthgrid::rig::Rig;
use depthgrid::robot::load_joints_csv;
use glam::DVec3;

fn main() -> Result<(), depthgrid::Error> {
    // Off line: the rig and its depth grid map (or DepthGridMap::load of a saved one).
    let rig = Rig::load(Path::new("assets/bundled/rig.toml"))?;
    let map = Arc::new(DepthGridMap::build(&rig, &mut |_fraction_done| {}));

    // The engine: on a hardware GPU if there is one, else on the CPU; the reason says which.
    let choice = Target::choose(Backend::Auto)?;
    eprintln!("{}", choice.reason);
    let mut engine = choice.target.engine(map)?;

    // Per frame: each camera's depth (from a driver: Frame::from_slices, metres, 0/NaN/inf =
    // invalid) and the robot's joint positions, which place its body from the URDF in every camera.
    let dir = Path::new("assets/bundled/frame");
    let joints = load_joints_csv(&dir.join("joints.csv"))?; // or JointPositions::set, per joint
    let robot = rig.robot.as_ref().expect("the bundled rig names its URDF").pose(&joints)?;
    let frame = Frame::load_images(&rig, dir)?.with_robot_body(&rig, &robot);
    engine.new_frame(&frame, RobotShadow::Geometry)?;

    // As often as the controller likes: control points in the world frame (metres), here the
    // tool tip, 0.178 m along the last link.
    let tip = robot.link_pose("link7").expect("a link of the URDF").transform_point(DVec3::new(0.0, 0.0, 0.178));
    let points = [ControlPoint { id: "tool".into(), position: tip, rho: 0.4 }];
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
