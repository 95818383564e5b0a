//! The bonds as VTU line cells (`dem_bond::vtu`): a three-particle chain with one bond pulled
//! apart, written as text and as appended binary, read back, and checked cell by cell; a bond
//! across a periodic boundary; and, where the Python `vtk` package is importable, the files
//! through its XML reader.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;
use dem_bond::runtime::{BondSet, Creation, Criterion, Strengths};
use dem_bond::vtu::{bonds_vtu, write_bonds_vtu, write_pvd, VtuEncoding};
use dem_bond::{Strength, TimoshenkoBond, TimoshenkoBonds};
use dem_core::{Domain, Material, Particles, Simulation, SimulationBuilder, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One data array read back: VTK type, number of components, values.
#[derive(Debug)]
struct Parsed {
    vtk_type: String,
    components: usize,
    values: Vec<f64>,
}

/// A parsed `.vtu`: (number of points, number of cells, arrays by name).
type Grid = (usize, usize, HashMap<String, Parsed>);

fn attr(tag: &str, name: &str) -> Option<String> {
    let key = format!(" {name}=\"");
    let i = tag.find(&key)? + key.len();
    let j = tag[i..].find('"')? + i;
    Some(tag[i..j].to_string())
}

/// Reads a VTU written by `bonds_vtu`, text or appended raw binary (UInt64 headers).
fn parse_vtu(bytes: &[u8]) -> Grid {
    // the XML part ends where the raw block starts
    let marker = b"<AppendedData encoding=\"raw\">";
    let (xml_end, blob) = match bytes.windows(marker.len()).position(|w| w == marker) {
        Some(i) => {
            let u = i + bytes[i..].iter().position(|&c| c == b'_').unwrap();
            (i, &bytes[u + 1..])
        }
        None => (bytes.len(), &bytes[..0]),
    };
    let xml = std::str::from_utf8(&bytes[..xml_end]).unwrap();
    assert!(xml.starts_with("<?xml") && xml.contains("<VTKFile type=\"UnstructuredGrid\""));
    let piece = &xml[xml.find("<Piece ").unwrap()..];
    let n_points: usize = attr(piece, "NumberOfPoints").unwrap().parse().unwrap();
    let n_cells: usize = attr(piece, "NumberOfCells").unwrap().parse().unwrap();
    let mut arrays = HashMap::new();
    let mut rest = xml;
    while let Some(i) = rest.find("<DataArray ") {
        rest = &rest[i..];
        let end = rest.find('>').unwrap();
        let tag = &rest[..end];
        let vtk_type = attr(tag, "type").unwrap();
        let name = attr(tag, "Name").unwrap();
        let components: usize = attr(tag, "NumberOfComponents").unwrap().parse().unwrap();
        let values: Vec<f64> = match attr(tag, "format").unwrap().as_str() {
            "ascii" => {
                let close = rest.find("</DataArray>").unwrap();
                rest[end + 1..close].split_whitespace().map(|s| s.parse::<f64>().unwrap()).collect()
            }
            "appended" => {
                let off: usize = attr(tag, "offset").unwrap().parse().unwrap();
                let n = u64::from_le_bytes(blob[off..off + 8].try_into().unwrap()) as usize;
                let data = &blob[off + 8..off + 8 + n];
                match vtk_type.as_str() {
                    "Float64" => data.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect(),
                    "Int64" => data
                        .chunks_exact(8)
                        .map(|c| i64::from_le_bytes(c.try_into().unwrap()) as f64)
                        .collect(),
                    "Int32" => data
                        .chunks_exact(4)
                        .map(|c| i32::from_le_bytes(c.try_into().unwrap()) as f64)
                        .collect(),
                    "UInt8" => data.iter().map(|&c| c as f64).collect(),
                    t => panic!("unexpected type {t}"),
                }
            }
            f => panic!("unexpected format {f}"),
        };
        arrays.insert(
            name,
            Parsed {
                vtk_type,
                components,
                values,
            },
        );
        rest = &rest[end..];
    }
    (n_points, n_cells, arrays)
}

/// Ids 7, 3, 12 at x = 0, 2R, 4R, bonded (3–7 and 3–12, λ = 0.5, σ_t = 10 MPa), all three moved
/// kinematically: 12 at +v, 7 at −v/10, so that bond 3–12 breaks in tension first.
fn pulled_chain() -> (Simulation, TimoshenkoBonds) {
    let mut b = SimulationBuilder::new(Domain::new(Vec3::repeat(-0.05), Vec3::repeat(0.05), [false; 3]));
    let m = b.material(Material::new("steel", RHO, 200e9, 0.3));
    for (id, k) in [(7u64, 0.0), (3, 1.0), (12, 2.0)] {
        b.particles_mut().push_sphere(id, Vec3::new(2.0 * R * k, 0.0, 0.0), R, RHO, m);
    }
    b.interaction(
        "steel",
        "steel",
        Box::new(dem_contact::LinearConfig {
            kn: 1e6,
            kt_ratio: 2.0 / 7.0,
            restitution: 1.0,
            friction: 0.0,
            rolling: Default::default(),
        }),
    );
    let p = b.particles_mut();
    for k in 0..3 {
        p.inv_mass[k] = 0.0;
        p.inv_inertia[k] = 0.0;
    }
    p.vel[0] = Vec3::new(-0.01, 0.0, 0.0);
    p.vel[2] = Vec3::new(0.1, 0.0, 0.0);
    b.skin(0.2 * R);
    let mut cfg = bond(0.5);
    cfg.gap = Some(1e-9);
    cfg.tensile_strength = Strength::Constant { value: 10e6 };
    let bonds = cfg.attach_to(&mut b).unwrap();
    b.dt(1e-9).force_dt(true);
    (b.build().unwrap(), bonds)
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem_bond_vtu_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Checks a parsed grid against the bonds and particles it was written from.
fn check_grid(g: &Grid, sim: &Simulation, bonds: TimoshenkoBonds) {
    let set = bond_set(sim, bonds);
    let (n_points, n_cells, a) = g;
    assert_eq!((*n_points, *n_cells), (3, 2), "3 bonded particles, 2 bonds");
    let types: Vec<(&str, &str)> = [
        ("Points", "Float64"),
        ("connectivity", "Int64"),
        ("offsets", "Int64"),
        ("types", "UInt8"),
        ("id", "Int64"),
        ("intact", "UInt8"),
        ("mode", "Int32"),
        ("break_time", "Float64"),
        ("axial_force", "Float64"),
        ("radius", "Float64"),
        ("TimeValue", "Float64"),
    ]
    .to_vec();
    for (name, t) in types {
        assert_eq!(a[name].vtk_type, t, "type of `{name}`");
    }
    assert_eq!(a["Points"].components, 3);
    assert_eq!(a["types"].values, vec![3.0, 3.0], "VTK_LINE cells");
    assert_eq!(a["offsets"].values, vec![2.0, 4.0]);
    assert_eq!(a["TimeValue"].values, vec![sim.time]);
    // bonds in id-pair order: (3, 7), (3, 12)
    assert_eq!(a["id_a"].values, vec![3.0, 3.0]);
    assert_eq!(a["id_b"].values, vec![7.0, 12.0]);
    let conn = &a["connectivity"].values;
    let pts = &a["Points"].values;
    let ids = &a["id"].values;
    assert_eq!(ids, &vec![3.0, 7.0, 12.0], "points in stable-id order");
    for c in 0..2 {
        for (e, want) in [(0, a["id_a"].values[c]), (1, a["id_b"].values[c])] {
            let pt = conn[2 * c + e] as usize;
            assert_eq!(ids[pt], want, "cell {c} end {e}: point {pt} is particle {want}");
            let k = sim.particles.find(want as u64).unwrap();
            let x = sim.particles.pos[k];
            assert_eq!(
                [pts[3 * pt], pts[3 * pt + 1], pts[3 * pt + 2]],
                [x.x, x.y, x.z],
                "current position of particle {want}"
            );
        }
    }
    // bond 3–7 intact and in tension, bond 3–12 broken in tension
    assert_eq!(a["intact"].values, vec![1.0, 0.0]);
    assert_eq!(a["mode"].values, vec![0.0, 1.0], "0 intact, 1 tensile");
    let e = set.events[0];
    assert_eq!(e.ids, (3, 12));
    assert_eq!(a["break_time"].values, vec![-1.0, e.time]);
    let axial = &a["axial_force"].values;
    assert!(
        axial[0] > 0.0 && axial[0] == set.forces[0].axial,
        "intact bond in tension: {axial:?}"
    );
    assert_eq!(axial[1], 0.0, "a broken bond carries no force");
    assert_eq!(a["radius"].values, vec![0.5 * R, 0.5 * R]);
    // the broken bond's line still spans its two (now separated) particles
    let (p3, p12) = (conn[2] as usize, conn[3] as usize);
    let gap = pts[3 * p12] - pts[3 * p3];
    assert!(gap > 2.0 * R, "crack opening: centres {gap:e} m apart");
}

/// Cell count, point count, cell types and the `intact` and `mode` arrays as read by the
/// Python `vtk` package, or `None` where it is not importable.
fn read_with_python_vtk(path: &Path) -> Option<String> {
    let ok = std::process::Command::new("python3")
        .args(["-c", "import vtk"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        return None;
    }
    let script = r#"
import sys, vtk
r = vtk.vtkXMLUnstructuredGridReader()
r.SetFileName(sys.argv[1])
r.Update()
g = r.GetOutput()
cd = g.GetCellData()
intact = cd.GetArray("intact")
mode = cd.GetArray("mode")
types = [g.GetCellType(i) for i in range(g.GetNumberOfCells())]
print(g.GetNumberOfCells(), g.GetNumberOfPoints(), types,
      [int(intact.GetValue(i)) for i in range(intact.GetNumberOfTuples())],
      [int(mode.GetValue(i)) for i in range(mode.GetNumberOfTuples())])
"#;
    let out = std::process::Command::new("python3")
        .args(["-c", script, path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "vtk reader: {}", String::from_utf8_lossy(&out.stderr));
    Some(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

#[test]
fn broken_and_intact_bonds_as_lines() {
    let (mut sim, bonds) = pulled_chain();
    assert_eq!(bond_set(&sim, bonds).len(), 2);
    // bond 3–12 breaks at σ_t L0/(E v) ≈ 11.4 µs; then a few more steps
    let mut steps = 0;
    while bond_set(&sim, bonds).n_broken() == 0 {
        sim.step().unwrap();
        steps += 1;
        assert!(steps < 20_000, "the bond did not break");
    }
    sim.run(50).unwrap();
    assert_eq!(bond_set(&sim, bonds).n_broken(), 1);
    let dir = scratch("chain");
    for enc in [VtuEncoding::Ascii, VtuEncoding::Binary] {
        let bytes = bonds_vtu(bond_set(&sim, bonds), &sim.particles, &sim.domain, sim.time, enc).unwrap();
        let g = parse_vtu(&bytes);
        check_grid(&g, &sim, bonds);
        let path = dir.join(format!("bonds_{:06}_{enc:?}.vtu", sim.step_count));
        write_bonds_vtu(&path, bond_set(&sim, bonds), &sim.particles, &sim.domain, sim.time, enc).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), bytes, "file and bytes agree");
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        assert!(!Path::new(&tmp).exists(), "no temporary file left");
        match read_with_python_vtk(&path) {
            Some(s) => {
                println!("vtk reader ({enc:?}): {s}");
                assert_eq!(s, "2 3 [3, 3] [1, 0] [0, 1]", "{enc:?}: cells, points, types, intact, mode");
            }
            None => println!("python3 with `vtk` not importable: reader check skipped"),
        }
    }
    write_pvd(&dir.join("bonds.pvd"), &[(0.0, "a.vtu".into()), (sim.time, "b.vtu".into())]).unwrap();
    let pvd = std::fs::read_to_string(dir.join("bonds.pvd")).unwrap();
    assert!(pvd.contains("type=\"Collection\"") && pvd.contains("file=\"a.vtu\"") && pvd.contains("file=\"b.vtu\""));
    assert_eq!(pvd.matches("<DataSet ").count(), 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn periodic_bond_ends_at_the_image() {
    // two touching particles across the periodic x boundary of a 20 R box
    let l = 20.0 * R;
    let domain = Domain::new(Vec3::zeros(), Vec3::repeat(l), [true, false, false]);
    let mut p = Particles::default();
    p.push_sphere(1, Vec3::new(0.5 * R, 5.0 * R, 5.0 * R), R, RHO, 0);
    p.push_sphere(2, Vec3::new(l - 1.5 * R, 5.0 * R, 5.0 * R), R, RHO, 0);
    p.push_sphere(3, Vec3::new(0.5 * R, 7.0 * R, 5.0 * R), R, RHO, 0);
    let mut set = BondSet::new(
        TimoshenkoBond::new(E, NU, 0.5),
        Creation {
            time: 0.0,
            materials: Vec::new(),
            criterion: Criterion::Gap(1e-9),
        },
        Strengths::default(),
    );
    set.create(&p, &domain).unwrap();
    assert_eq!((set.id_a.clone(), set.id_b.clone()), (vec![1, 1], vec![2, 3]));
    let (n_points, n_cells, a) = parse_vtu(&bonds_vtu(&set, &p, &domain, 0.0, VtuEncoding::Ascii).unwrap());
    assert_eq!((n_points, n_cells), (4, 2), "three particles and one image point");
    assert_eq!(a["id"].values, vec![1.0, 2.0, 3.0, 2.0]);
    assert_eq!(a["image"].values, vec![0.0, 0.0, 0.0, 1.0]);
    let conn = &a["connectivity"].values;
    assert_eq!(conn, &vec![0.0, 3.0, 0.0, 2.0], "bond 1–2 ends at the image of 2");
    let x = |k: usize| {
        Vec3::new(
            a["Points"].values[3 * k],
            a["Points"].values[3 * k + 1],
            a["Points"].values[3 * k + 2],
        )
    };
    assert!((x(3) - x(0) - Vec3::new(-2.0 * R, 0.0, 0.0)).norm() < 1e-15, "image at x_1 − 2R");
    assert!(a["intact"].values.iter().all(|&v| v == 1.0) && a["mode"].values.iter().all(|&v| v == 0.0));
    // an empty set is a valid, empty grid
    let empty = BondSet::new(TimoshenkoBond::new(E, NU, 0.5), set.creation.clone(), Strengths::default());
    for enc in [VtuEncoding::Ascii, VtuEncoding::Binary] {
        let (np, nc, a) = parse_vtu(&bonds_vtu(&empty, &p, &domain, 0.0, enc).unwrap());
        assert_eq!((np, nc, a["connectivity"].values.len()), (0, 0, 0));
    }
}
