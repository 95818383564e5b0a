//! Infinite planes in the wall VTU are drawn as their cross-section with the domain box
//! (issue 21): every written point lies inside the box and on its plane, the triangles of a
//! plane face along its normal and add up to the analytic cross-section area (a floor: the
//! box's x-y area; a tilted rectangle; a corner triangle; the regular hexagon of a cube), a
//! plane that misses the box adds nothing, and the files (the empty one included) read back
//! with the real VTK reader (Python `vtk`; skipped, with a message, only where it is not
//! installed). The time of a VTU file reads back bit for bit.
#![allow(clippy::unwrap_used, clippy::type_complexity)]

use dem_core::Vec3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-io-clip-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A scenario with the box `[lo, hi]`, a few particles and the planes `(point, normal)`.
fn scenario(lo: [f64; 3], hi: [f64; 3], planes: &[([f64; 3], [f64; 3])]) -> String {
    let mut s = format!(
        r#"
gravity = [0.0, 0.0, -9.81]
seed = 3
[domain]
lo = {lo:?}
hi = {hi:?}
[[material]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.3
[[material]]
name = "steel"
youngs_modulus = inf
poisson_ratio = 0.3
[[interaction]]
materials = ["glass", "glass"]
law = {{ type = "hertz_mindlin", restitution = 0.5, friction = 0.5 }}
[[interaction]]
materials = ["glass", "steel"]
law = {{ type = "hertz_mindlin", restitution = 0.5, friction = 0.5 }}
[[particles]]
material = "glass"
random = {{ lo = {lo:?}, hi = {hi:?}, count = 3 }}
radius_range = [0.0005, 0.0006]
[[stage]]
steps = 1
"#
    );
    for (p, n) in planes {
        s += &format!("[[wall]]\ntype = \"plane\"\nmaterial = \"steel\"\npoint = {p:?}\nnormal = {n:?}\n");
    }
    s
}

fn load(dir: &Path, text: &str) -> dem_io::Scenario {
    dem_contact::link();
    dem_geometry::link();
    let path = dir.join("s.toml");
    std::fs::write(&path, text).unwrap();
    dem_io::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// The appended arrays of a VTU written by dem-io, by name (raw bytes without the header).
fn arrays(bytes: &[u8]) -> HashMap<String, Vec<u8>> {
    let find = |from: usize, pat: &[u8]| bytes[from..].windows(pat.len()).position(|w| w == pat).map(|k| from + k);
    let blob = find(0, b"<AppendedData encoding=\"raw\">").unwrap();
    let blob = find(blob, b"_").unwrap() + 1;
    let header = String::from_utf8_lossy(&bytes[..blob]).to_string();
    let mut out = HashMap::new();
    for tag in header.split("<DataArray ").skip(1) {
        let attr = |k: &str| tag.split(&format!("{k}=\"")).nth(1).unwrap().split('"').next().unwrap().to_string();
        let off = blob + attr("offset").parse::<usize>().unwrap();
        let n = u64::from_le_bytes(bytes[off..off + 8].try_into().unwrap()) as usize;
        out.insert(attr("Name"), bytes[off + 8..off + 8 + n].to_vec());
    }
    out
}

fn f64s(b: &[u8]) -> Vec<f64> {
    b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
}

fn i64s(b: &[u8]) -> Vec<i64> {
    b.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect()
}

fn i32s(b: &[u8]) -> Vec<i32> {
    b.chunks_exact(4).map(|c| i32::from_le_bytes(c.try_into().unwrap())).collect()
}

/// Points, triangles and their wall index, as written.
fn mesh(bytes: &[u8]) -> (Vec<Vec3>, Vec<[usize; 3]>, Vec<i32>) {
    let a = arrays(bytes);
    let pts: Vec<Vec3> = f64s(&a["Points"]).chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
    let conn = i64s(&a["connectivity"]);
    let offs = i64s(&a["offsets"]);
    assert!(a["types"].iter().all(|&t| t == 5), "triangles only");
    assert_eq!(offs, (1..=offs.len() as i64).map(|k| 3 * k).collect::<Vec<_>>());
    let tris = conn
        .chunks_exact(3)
        .map(|c| [c[0] as usize, c[1] as usize, c[2] as usize])
        .collect();
    (pts, tris, i32s(&a["wall"]))
}

/// Checks the written walls against the planes and returns the area of each plane (m²).
fn check_planes(bytes: &[u8], lo: Vec3, hi: Vec3, planes: &[([f64; 3], [f64; 3])]) -> Vec<f64> {
    let (pts, tris, wall) = mesh(bytes);
    let size = (hi - lo).norm();
    for p in &pts {
        for a in 0..3 {
            assert!(
                p[a] >= lo[a] - 1e-12 * size && p[a] <= hi[a] + 1e-12 * size,
                "point {p:?} outside the box on axis {a}"
            );
        }
    }
    let mut area = vec![0.0; planes.len()];
    for (t, &w) in tris.iter().zip(&wall) {
        let (p0, n) = (Vec3::from(planes[w as usize].0), Vec3::from(planes[w as usize].1).normalize());
        for &k in t {
            let d = (pts[k] - p0).dot(&n);
            assert!(d.abs() <= 1e-12 * size, "point {:?} is {d:e} m off plane {w}", pts[k]);
        }
        let c = (pts[t[1]] - pts[t[0]]).cross(&(pts[t[2]] - pts[t[0]]));
        assert!(c.dot(&n) > 0.0, "triangle {t:?} of plane {w} faces against its normal");
        area[w as usize] += 0.5 * c.norm();
    }
    area
}

/// What the VTK reader finds in a VTU file: "points cells" and every point and cell, or `None`
/// when Python's `vtk` is not installed.
fn vtk_read(path: &Path) -> Option<String> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/read_walls_vtk.py");
    let res = match Command::new("python3").arg(&script).arg(path).output() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("skipping the VTK read-back: cannot start python3: {e}");
            return None;
        }
    };
    let stdout = String::from_utf8_lossy(&res.stdout).to_string();
    if stdout.starts_with("MISSING-VTK") {
        eprintln!("skipping the VTK read-back: the Python `vtk` package is not installed ({stdout})");
        return None;
    }
    assert!(
        res.status.success(),
        "VTK failed to read {}:\n{stdout}\n{}",
        path.display(),
        String::from_utf8_lossy(&res.stderr)
    );
    Some(stdout)
}

/// The VTK reader sees exactly the points, triangles and wall indices written.
fn vtk_agrees(path: &Path) {
    let Some(text) = vtk_read(path) else {
        return;
    };
    let (pts, tris, wall) = mesh(&std::fs::read(path).unwrap());
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), format!("GRID {} {}", pts.len(), tris.len()));
    let (mut np, mut nc) = (0, 0);
    for l in lines {
        let w: Vec<&str> = l.split_whitespace().collect();
        match w[0] {
            "POINT" => {
                for a in 0..3 {
                    assert_eq!(w[1 + a].parse::<f64>().unwrap().to_bits(), pts[np][a].to_bits(), "point {np}");
                }
                np += 1;
            }
            "CELL" => {
                assert_eq!(w[1], "5", "VTK_TRIANGLE");
                let ids: Vec<usize> = w[2..5].iter().map(|s| s.parse().unwrap()).collect();
                assert_eq!(ids, tris[nc].to_vec(), "cell {nc}");
                assert_eq!(w[5].parse::<i32>().unwrap(), wall[nc], "wall of cell {nc}");
                nc += 1;
            }
            _ => panic!("unexpected line {l}"),
        }
    }
    assert_eq!((np, nc), (pts.len(), tris.len()));
}

#[test]
fn planes_are_drawn_as_their_cross_section_with_the_box() {
    let dir = tmp("box");
    let (lo, hi) = ([-0.01, 0.0, 0.0], [0.01, 0.02, 0.03]);
    let planes = [
        // the floor: the bottom face, 0.02 × 0.02 m²
        ([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        // y + z = 0.025: a rectangle 0.02 m (x) by 0.02 √2 m (from (y, z) = (0, 0.025) to (0.02, 0.005))
        ([0.0, 0.01, 0.015], [0.0, 1.0, 1.0]),
        // cuts the corner lo at 5 mm along each edge: an equilateral triangle of side 5√2 mm
        ([-0.005, 0.0, 0.0], [1.0, 1.0, 1.0]),
        // above the box: nothing
        ([0.0, 0.0, 0.1], [0.0, 0.0, -1.0]),
        // touches the box along the edge x = 0.01, z = 0 only: nothing
        ([0.01, 0.0, 0.0], [-1.0, 0.0, 1.0]),
    ];
    let sc = load(&dir, &scenario(lo, hi, &planes));
    let path = dir.join("walls.vtu");
    dem_io::vtu::write_walls_vtu(&path, &sc.sim).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(
        bytes,
        dem_io::vtu::walls_vtu(&sc.sim),
        "the checked writer writes walls_vtu's bytes"
    );
    let area = check_planes(&bytes, Vec3::from(lo), Vec3::from(hi), &planes);
    let want = [0.02 * 0.02, 0.02 * 0.02 * 2f64.sqrt(), 3f64.sqrt() / 2.0 * 0.005 * 0.005, 0.0, 0.0];
    for (w, (a, b)) in area.iter().zip(want).enumerate() {
        assert!((a - b).abs() <= 1e-12 * b, "plane {w}: area {a:e} m², analytic {b:e} m²");
    }
    let (pts, tris, _) = mesh(&bytes);
    assert_eq!((pts.len(), tris.len()), (4 + 4 + 3, 2 + 2 + 1), "a fan per polygon, no point twice");
    vtk_agrees(&path);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_cube_cut_through_its_centre_gives_the_regular_hexagon() {
    let dir = tmp("cube");
    let (lo, hi) = ([1.0, 2.0, 3.0], [2.0, 3.0, 4.0]);
    let planes = [([1.5, 2.5, 3.5], [-1.0, -1.0, -1.0])];
    let sc = load(&dir, &scenario(lo, hi, &planes));
    let path = dir.join("walls.vtu");
    dem_io::vtu::write_walls_vtu(&path, &sc.sim).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let area = check_planes(&bytes, Vec3::from(lo), Vec3::from(hi), &planes);
    // side √2/2 m: 3√3/2 · s² = 3√3/4 m²
    let want = 3.0 * 3f64.sqrt() / 4.0;
    assert!(
        (area[0] - want).abs() <= 1e-12 * want,
        "hexagon area {} m², analytic {want} m²",
        area[0]
    );
    let (pts, tris, _) = mesh(&bytes);
    assert_eq!((pts.len(), tris.len()), (6, 4));
    for p in &pts {
        assert!(((p - Vec3::new(1.5, 2.5, 3.5)).norm() - 0.5f64.sqrt()).abs() < 1e-12, "{p:?}");
    }
    vtk_agrees(&path);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn walls_that_all_miss_the_box_give_an_empty_valid_vtu() {
    let dir = tmp("empty");
    let (lo, hi) = ([0.0, 0.0, 0.0], [0.01, 0.01, 0.01]);
    let planes = [([0.0, 0.0, -0.5], [0.0, 0.0, 1.0]), ([0.02, 0.0, 0.0], [1.0, 0.0, 0.0])];
    let sc = load(&dir, &scenario(lo, hi, &planes));
    let path = dir.join("walls.vtu");
    dem_io::vtu::write_walls_vtu(&path, &sc.sim).unwrap();
    let (pts, tris, wall) = mesh(&std::fs::read(&path).unwrap());
    assert!(pts.is_empty() && tris.is_empty() && wall.is_empty());
    if let Some(text) = vtk_read(&path) {
        assert_eq!(text.trim(), "GRID 0 0");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn polygon_corner_cases() {
    use dem_io::vtu::plane_box_polygon;
    let (lo, hi) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 2.0, 3.0));
    // a plane through a face: its four corners, counter-clockwise about the normal
    let p = plane_box_polygon(&Vec3::new(0.3, 0.0, 0.0), &Vec3::new(0.0, -2.0, 0.0), &lo, &hi);
    assert_eq!(p.len(), 4);
    for k in 0..4 {
        let (a, b, c) = (p[k], p[(k + 1) % 4], p[(k + 2) % 4]);
        assert!((b - a).cross(&(c - b)).dot(&Vec3::new(0.0, -1.0, 0.0)) > 0.0, "{p:?}");
    }
    // a plane through one corner only, outside, zero or non-finite normals: nothing
    for (pt, n) in [
        (Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 1.0, 1.0)),
        (Vec3::new(5.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0)),
        (Vec3::new(0.5, 0.5, 0.5), Vec3::zeros()),
        (Vec3::new(0.5, 0.5, 0.5), Vec3::new(f64::NAN, 0.0, 1.0)),
        (Vec3::new(f64::NAN, 0.5, 0.5), Vec3::new(0.0, 0.0, 1.0)),
    ] {
        assert!(plane_box_polygon(&pt, &n, &lo, &hi).is_empty(), "{pt:?} {n:?}");
    }
    // far from the origin: still inside the box and on the plane
    let (lo2, hi2) = (Vec3::new(1e8, 1e8, 1e8), Vec3::new(1e8 + 0.01, 1e8 + 0.01, 1e8 + 0.01));
    let c = (lo2 + hi2) * 0.5;
    let n = Vec3::new(0.3, -0.2, 1.0).normalize();
    let p = plane_box_polygon(&c, &n, &lo2, &hi2);
    assert!(p.len() >= 4, "{p:?}");
    for q in &p {
        assert!((0..3).all(|a| q[a] >= lo2[a] && q[a] <= hi2[a]), "{q:?}");
        assert!((q - c).dot(&n).abs() < 1e-12 * 1e8, "{q:?}");
    }
}

#[test]
fn the_time_of_a_vtu_reads_back_exactly() {
    let dir = tmp("time");
    let planes = [([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])];
    let mut sc = load(&dir, &scenario([0.0; 3], [0.01; 3], &planes));
    sc.sim.time = 0.1 + 0.2;
    let (pp, wp) = (dir.join("p.vtu"), dir.join("w.vtu"));
    dem_io::vtu::write_particles_vtu(&pp, &sc.sim).unwrap();
    dem_io::vtu::write_walls_vtu(&wp, &sc.sim).unwrap();
    for p in [&pp, &wp] {
        assert_eq!(dem_io::vtu::read_vtu_time(p).unwrap().to_bits(), (0.1f64 + 0.2).to_bits());
    }
    std::fs::write(dir.join("bad.vtu"), "<VTKFile>").unwrap();
    let e = dem_io::vtu::read_vtu_time(&dir.join("bad.vtu")).unwrap_err().to_string();
    assert!(e.contains("bad.vtu") && e.contains("TimeValue"), "{e}");
    for off in ["18446744073709551615", "99999999999999999999999", "16", "x"] {
        let text = format!(
            "<VTKFile><DataArray type=\"Float64\" Name=\"TimeValue\" offset=\"{off}\"/><AppendedData encoding=\"raw\">\n _12345678"
        );
        std::fs::write(dir.join("odd.vtu"), text).unwrap();
        let e = dem_io::vtu::read_vtu_time(&dir.join("odd.vtu")).unwrap_err().to_string();
        assert!(e.contains("odd.vtu") && e.contains("TimeValue"), "offset {off}: {e}");
    }
    let e = dem_io::vtu::read_vtu_time(&dir.join("none.vtu")).unwrap_err().to_string();
    assert!(e.contains("none.vtu"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
