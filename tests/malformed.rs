//! The kept corpus of malformed inputs (`tests/data/malformed/<target>/`), run through the same
//! entry points as the fuzz targets (`fuzz/entry_points.rs`). A file named `ok-*` must load; a
//! file named `bad-*` must give its loader's typed error; a fuzzer's reproducer (`crash-*`,
//! `oom-*`, `timeout-*`) may do either. None may panic. (Text that is not UTF-8 is refused as
//! `read_to_string` refuses it, with `Error::Io`.)

use std::path::{Path, PathBuf};

use depthgrid::Error;
use depthgrid::frame::DepthFormat;
use depthgrid::robot::mesh::MeshReadError;

#[path = "../fuzz/entry_points.rs"]
mod entry_points;

/// Every file of the corpus `target`, sorted, with its bytes.
fn corpus(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/malformed").join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a readable directory entry").path())
        .collect();
    files.sort();
    assert!(files.len() >= 10, "{}: the corpus has only {} files", dir.display(), files.len());
    files
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (p, bytes)
        })
        .collect()
}

/// What a corpus file's name says it must do.
#[derive(Debug, PartialEq)]
enum Expect {
    Ok,
    Error,
    Either,
}

fn expect(path: &Path) -> Expect {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
    match name.split('-').next() {
        Some("ok") => Expect::Ok,
        Some("bad") => Expect::Error,
        Some("crash" | "oom" | "timeout" | "slow") => Expect::Either,
        _ => panic!("{}: a corpus file is named ok-*, bad-* or by the fuzzer (crash-*, ...)", path.display()),
    }
}

/// Checks one result against the file's name: `typed` says whether an error is the loader's own.
#[track_caller]
fn check(path: &Path, result: depthgrid::Result<()>, typed: fn(&Error) -> bool) {
    check_with(path, result, |e| {
        assert!(!e.to_string().trim().is_empty(), "{}: an empty message", path.display());
        typed(e)
    });
}

/// [`check`] for a loader with its own error type.
#[track_caller]
fn check_with<E: std::fmt::Debug>(path: &Path, result: Result<(), E>, typed: impl Fn(&E) -> bool) {
    match (expect(path), result) {
        (Expect::Ok | Expect::Either, Ok(())) => {}
        (Expect::Error | Expect::Either, Err(e)) => {
            assert!(typed(&e), "{}: an error of another kind: {e:?}", path.display());
        }
        (Expect::Ok, Err(e)) => panic!("{}: refused: {e:?}", path.display()),
        (Expect::Error, Ok(())) => panic!("{}: accepted", path.display()),
    }
}

#[test]
fn rig_corpus() {
    for (path, bytes) in corpus("rig") {
        check(&path, entry_points::rig(&bytes), |e| {
            matches!(e, Error::RigSyntax { .. } | Error::RigField { .. } | Error::Io { .. })
        });
    }
}

#[test]
fn depth_image_corpus() {
    let frame = |e: &Error| matches!(e, Error::Frame { camera, .. } if camera == "fuzz");
    for (path, bytes) in corpus("depth_image") {
        let formats = match DepthFormat::from_path(&path) {
            Some(format) => vec![format],
            // Not named for a format: neither decoder may take it for an image.
            None => vec![DepthFormat::Png16, DepthFormat::ExrF32],
        };
        for format in formats {
            check(&path, entry_points::depth_image(&bytes, format), frame);
        }
    }
}

#[test]
fn points_csv_corpus() {
    for (path, bytes) in corpus("points_csv") {
        check(&path, entry_points::points_csv(&bytes), |e| matches!(e, Error::Points { .. } | Error::Io { .. }));
    }
}

#[test]
fn map_corpus() {
    let map = |e: &Error| matches!(e, Error::Map { .. });
    for (path, bytes) in corpus("map") {
        let [as_is, after_header] = entry_points::map(&bytes);
        check(&path, as_is, map);
        // After a valid header a whole map file is never a map (its own header comes twice).
        if expect(&path) != Expect::Either {
            assert!(after_header.as_ref().is_err_and(map), "{}: after a header: {after_header:?}", path.display());
        }
    }
}

/// The seed map is the map the fuzz rig builds today: a format change must regenerate it.
#[test]
fn map_seed_is_current() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/malformed/map/ok-fuzz-rig.map");
    assert!(std::fs::read(&path).unwrap() == entry_points::valid_map(), "{} is stale", path.display());
}

#[test]
fn urdf_corpus() {
    for (path, bytes) in corpus("urdf") {
        check(&path, entry_points::urdf(&bytes), |e| matches!(e, Error::Robot { .. } | Error::Io { .. }));
    }
}

#[test]
fn mesh_corpus() {
    for (path, bytes) in corpus("mesh") {
        let formats = match path.extension().and_then(|e| e.to_str()) {
            Some(ext @ ("stl" | "obj")) => vec![ext],
            // Not named for a format: neither reader may take it for a mesh.
            _ => vec!["stl", "obj"],
        };
        for format in formats {
            check_with(&path, entry_points::mesh(&bytes, format), |e| match e {
                MeshReadError::Format(_) => false,
                MeshReadError::Unreadable(m) => !m.trim().is_empty(),
                MeshReadError::Empty => true,
            });
        }
    }
}

#[test]
fn joints_csv_corpus() {
    for (path, bytes) in corpus("joints_csv") {
        check(&path, entry_points::joints_csv(&bytes), |e| match e {
            Error::Joints { path, .. } => path == Path::new("<fuzz joints>"),
            Error::Io { .. } => true,
            _ => false,
        });
    }
}

#[test]
fn points_corpus() {
    for (path, bytes) in corpus("points") {
        check(&path, entry_points::points(&bytes), |e| matches!(e, Error::Points { .. } | Error::Io { .. }));
    }
}
