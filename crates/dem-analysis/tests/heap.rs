//! The heap readings on synthetic beds with known answers: lattices of spheres and of dimers
//! of known solid fraction, cones of spheres of known angle, and a snapshot written in the
//! `dem run` VTU format and read back.
#![allow(clippy::unwrap_used)]

use dem_analysis::heap::{lens_volume, sphere_volume, Bed, ClumpRow, Member};
use dem_analysis::{angle_of_repose, heap_core_region, solid_fraction, CgInputError, Region, ReposeConfig};
use dem_core::Vec3;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

const MM: f64 = 1e-3;

fn sphere(id: u64, p: Vec3, r: f64) -> Member {
    Member {
        id,
        pos: p,
        radius: r,
        clump: None,
    }
}

/// Spheres of radius 0.5 mm on a simple cubic lattice of spacing 1 mm, centres at (i + ½) mm,
/// filling [0, 10] mm³: φ = π/6 in any box of whole cells.
fn cubic_bed() -> Bed {
    let mut members = Vec::new();
    for i in 0..10 {
        for j in 0..10 {
            for k in 0..10 {
                let p = Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * MM;
                members.push(sphere(members.len() as u64, p, 0.5 * MM));
            }
        }
    }
    Bed {
        time: 0.0,
        members,
        clumps: Vec::new(),
    }
}

/// `paired(1 mm, 1.5)` dimers along x touching end to end and side by side: cells of
/// 1.5 × 1 × 1 mm, φ = (9π/4 r³) / 1.5 mm³ = 0.589049 (their summed spheres would give 0.698).
fn dimer_bed(with_table: bool) -> Bed {
    let mut members = Vec::new();
    let mut clumps = Vec::new();
    for i in 0..10 {
        for j in 0..10 {
            for k in 0..10 {
                let c = Vec3::new(1.5 * i as f64 + 0.75, j as f64 + 0.5, k as f64 + 0.5) * MM;
                let id = clumps.len() as u64;
                for dx in [-0.25, 0.25] {
                    members.push(Member {
                        id: members.len() as u64,
                        pos: c + Vec3::new(dx * MM, 0.0, 0.0),
                        radius: 0.5 * MM,
                        clump: Some(id),
                    });
                }
                clumps.push(ClumpRow { id, com: c, mass: 1.0 });
            }
        }
    }
    Bed {
        time: 0.0,
        members,
        clumps: if with_table { clumps } else { Vec::new() },
    }
}

#[test]
fn lens_volume_gives_the_exact_dimer_union() {
    let r = 0.5 * MM;
    // clumps.md §2.2: AR 1.5 (spacing r) gives V = 9/4 π r³
    let v = 2.0 * sphere_volume(r) - lens_volume(r, r, r);
    assert!((v / (2.25 * PI * r.powi(3)) - 1.0).abs() < 1e-12, "{v}");
    assert_eq!(lens_volume(r, r, 2.0 * r), 0.0);
    assert!((lens_volume(r, 0.2 * r, 0.1 * r) / sphere_volume(0.2 * r) - 1.0).abs() < 1e-12);
    // unequal spheres: against a numerical integration of the lens slices
    let (a, b, d) = (1.0, 0.6, 1.2);
    let x0 = (d * d + a * a - b * b) / (2.0 * d);
    let n = 200_000;
    let mut num = 0.0;
    for s in 0..n {
        let x = d - b + (a - (d - b)) * (s as f64 + 0.5) / n as f64;
        let rho2 = if x < x0 { b * b - (x - d).powi(2) } else { a * a - x * x };
        num += PI * rho2.max(0.0) * (a - (d - b)) / n as f64;
    }
    assert!((lens_volume(a, b, d) / num - 1.0).abs() < 1e-6, "{} vs {num}", lens_volume(a, b, d));
}

#[test]
fn cubic_lattice_has_solid_fraction_pi_over_6() {
    let bed = cubic_bed();
    let region = Region::Box {
        lo: [2.0 * MM; 3],
        hi: [8.0 * MM; 3],
    };
    let f = solid_fraction(&bed, &region, None).unwrap();
    let want = PI / 6.0;
    println!("cubic lattice: {} (π/6 = {want}), centres {}", f.lattice, f.centres);
    assert!((f.lattice - want).abs() < 2e-3, "lattice {} vs {want}", f.lattice);
    assert!((f.centres - want).abs() < 1e-12, "centres {} vs {want}", f.centres);
    assert_eq!(f.bodies, 216);
    // a coarser lattice, not commensurate with the packing, still within 5e-3
    let f = solid_fraction(&bed, &region, Some(0.13 * MM)).unwrap();
    assert!((f.lattice - want).abs() < 5e-3, "coarse lattice {}", f.lattice);
}

#[test]
fn a_cylinder_holds_the_volume_of_a_sphere_cut_by_its_base() {
    // a sphere of radius 1 mm on the axis of a cylinder of radius 2 mm, its centre on the
    // cylinder's bottom: half the sphere inside, φ = (2/3 π r³) / (π R² H) = 1/24
    let cyl = Region::Cylinder {
        x: 1.0 * MM,
        y: -MM,
        radius: 2.0 * MM,
        z_lo: 0.0,
        z_hi: 4.0 * MM,
    };
    for (z, want) in [(0.0, 1.0 / 24.0), (2.0 * MM, 1.0 / 12.0), (-1.5 * MM, 0.0)] {
        let bed = Bed {
            time: 0.0,
            members: vec![sphere(0, Vec3::new(1.0 * MM, -MM, z), 1.0 * MM)],
            clumps: Vec::new(),
        };
        let f = solid_fraction(&bed, &cyl, None).unwrap();
        assert!(
            (f.lattice - want).abs() < 0.01 * want.max(0.01),
            "z = {z}: lattice {} vs {want}",
            f.lattice
        );
        assert!((cyl.volume() / (16.0 * PI * MM.powi(3)) - 1.0).abs() < 1e-12);
    }
}

#[test]
fn dimer_lattice_counts_each_union_once() {
    let want = 2.25 * PI * 0.125 / 1.5;
    let region = Region::Box {
        lo: [3.0 * MM, 2.0 * MM, 2.0 * MM],
        hi: [12.0 * MM, 8.0 * MM, 8.0 * MM],
    };
    for table in [false, true] {
        let bed = dimer_bed(table);
        let bodies = bed.bodies();
        assert_eq!(bodies.len(), 1000);
        let v = 2.25 * PI * (0.5 * MM).powi(3);
        assert!(bodies.iter().all(|b| (b.volume / v - 1.0).abs() < 1e-12));
        let f = solid_fraction(&bed, &region, None).unwrap();
        println!("dimer lattice: {} ({want})", f.lattice);
        assert!((f.lattice - want).abs() < 2e-3, "lattice {} vs {want}", f.lattice);
        assert!((f.centres - want).abs() < 1e-9, "centres {} vs {want}", f.centres);
        assert_eq!(f.bodies, 6 * 6 * 6);
    }
}

/// A cone of spheres (radius 0.25 mm, simple cubic lattice of 0.5 mm) of angle `deg` on a
/// plate of radius `big_r` about (cx, cy), base at z = 0: a sphere is kept when its top lies
/// below the cone surface h(r) = R tan θ − r tan θ.
fn cone(deg: f64, big_r: f64, cx: f64, cy: f64) -> Bed {
    let t = deg.to_radians().tan();
    let (a, rad) = (0.5 * MM, 0.25 * MM);
    let mut members = Vec::new();
    let n = (big_r / a) as i64 + 1;
    for i in -n..=n {
        for j in -n..=n {
            let (x, y) = (i as f64 * a, j as f64 * a);
            let r = x.hypot(y);
            if r > big_r {
                continue;
            }
            let mut k = 0;
            loop {
                let z = (k as f64 + 0.5) * a;
                if z + rad > (big_r - r) * t {
                    break;
                }
                members.push(sphere(members.len() as u64, Vec3::new(cx + x, cy + y, z), rad));
                k += 1;
            }
        }
    }
    Bed {
        time: 0.0,
        members,
        clumps: Vec::new(),
    }
}

#[test]
fn cones_give_their_angle() {
    for (deg, cx, cy) in [(20.0, 0.0, 0.0), (30.0, 3.0 * MM, -2.0 * MM), (40.0, 0.0, 0.0)] {
        let big_r = 15.0 * MM;
        let bed = cone(deg, big_r, cx, cy);
        let mut cfg = ReposeConfig::new(big_r);
        let a = angle_of_repose(&bed, &cfg).unwrap();
        println!(
            "cone {deg}°: {:.3}° ± {:.3}° ({} spheres)",
            a.angle_deg,
            a.std_error_deg,
            bed.members.len()
        );
        assert!((a.angle_deg - deg).abs() < 1.5, "cone {deg}°: measured {}°", a.angle_deg);
        assert!(
            (a.centre[0] - cx).abs() < 0.2 * MM && (a.centre[1] - cy).abs() < 0.2 * MM,
            "{:?}",
            a.centre
        );
        assert!(a.base_z.abs() < 1e-12);
        assert!(a.std_error_deg.is_finite() && a.std_error_deg < 1.5, "{a:?}");
        // the given centre gives the same
        cfg.centre = Some([cx, cy]);
        let b = angle_of_repose(&bed, &cfg).unwrap();
        assert!((b.angle_deg - a.angle_deg).abs() < 0.5);
        // the default core region lies under the surface and holds about the packing's π/6
        // (within 5 %: its height is not a whole number of the lattice's 1 mm layers)
        let core = heap_core_region(&bed, &a, &cfg).unwrap();
        let (_, hi) = core.bounds();
        assert!(hi[2] < a.apex_height - 0.2 * big_r * deg.to_radians().tan());
        let f = solid_fraction(&bed, &core, None).unwrap();
        assert!(
            (f.lattice / (PI / 6.0) - 1.0).abs() < 0.05,
            "cone {deg}° core {} ({core:?})",
            f.lattice
        );
    }
}

#[test]
fn bad_settings_are_input_errors() {
    let bed = cone(30.0, 10.0 * MM, 0.0, 0.0);
    let is_input = |e: anyhow::Error| e.chain().any(|c| c.downcast_ref::<CgInputError>().is_some());
    let mut cfg = ReposeConfig::new(10.0 * MM);
    cfg.fit = [0.8, 0.2];
    assert!(is_input(angle_of_repose(&bed, &cfg).unwrap_err()));
    let mut cfg = ReposeConfig::new(f64::NAN);
    assert!(is_input(angle_of_repose(&bed, &cfg).unwrap_err()));
    cfg = ReposeConfig::new(10.0 * MM);
    cfg.sectors = 0;
    assert!(is_input(angle_of_repose(&bed, &cfg).unwrap_err()));
    cfg = ReposeConfig::new(10.0 * MM);
    cfg.centre = Some([1.0, 1.0]); // no heap there
    assert!(is_input(angle_of_repose(&bed, &cfg).unwrap_err()));
    let empty = Region::Box {
        lo: [0.0; 3],
        hi: [1.0, 0.0, 1.0],
    };
    assert!(is_input(solid_fraction(&bed, &empty, None).unwrap_err()));
    let far = Region::Box {
        lo: [0.0; 3],
        hi: [1e-3; 3],
    };
    assert!(is_input(solid_fraction(&bed, &far, Some(-1.0)).unwrap_err()));
}

// --- a snapshot in the `dem run` format ------------------------------------------------

/// A particle VTU as dem-io writes it (appended raw, UInt64 headers): TimeValue, then point
/// data id, radius, clump_id, then Points.
fn write_vtu(path: &Path, time: f64, members: &[Member]) {
    let mut xml = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <UnstructuredGrid>\n    <FieldData>\n",
    );
    let mut blob = Vec::new();
    let mut decl = |xml: &mut String, t: &str, name: &str, comps: usize, bytes: Vec<u8>, extra: &str| {
        xml.push_str(&format!(
            "        <DataArray type=\"{t}\" Name=\"{name}\" NumberOfComponents=\"{comps}\"{extra} format=\"appended\" offset=\"{}\"/>\n",
            blob.len()
        ));
        blob.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
        blob.extend_from_slice(&bytes);
    };
    decl(
        &mut xml,
        "Float64",
        "TimeValue",
        1,
        time.to_le_bytes().to_vec(),
        " NumberOfTuples=\"1\"",
    );
    xml.push_str(&format!(
        "    </FieldData>\n    <Piece NumberOfPoints=\"{0}\" NumberOfCells=\"{0}\">\n      <PointData>\n",
        members.len()
    ));
    let ids = members.iter().flat_map(|m| (m.id as i64).to_le_bytes()).collect();
    decl(&mut xml, "Int64", "id", 1, ids, "");
    let r = members.iter().flat_map(|m| m.radius.to_le_bytes()).collect();
    decl(&mut xml, "Float64", "radius", 1, r, "");
    let c = members
        .iter()
        .flat_map(|m| m.clump.map_or(-1, |c| c as i64).to_le_bytes())
        .collect();
    decl(&mut xml, "Int64", "clump_id", 1, c, "");
    let mi = members.iter().flat_map(|_| 0i32.to_le_bytes()).collect();
    decl(&mut xml, "Int32", "member_index", 1, mi, "");
    xml.push_str("      </PointData>\n      <Points>\n");
    let p = members
        .iter()
        .flat_map(|m| [m.pos.x, m.pos.y, m.pos.z])
        .flat_map(f64::to_le_bytes)
        .collect();
    decl(&mut xml, "Float64", "Points", 3, p, "");
    xml.push_str("      </Points>\n    </Piece>\n  </UnstructuredGrid>\n  <AppendedData encoding=\"raw\">\n   _");
    let mut out = xml.into_bytes();
    out.extend_from_slice(&blob);
    out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
    std::fs::write(path, out).unwrap();
}

fn write_table(path: &Path, rows: &[ClumpRow]) {
    let mut s = String::from("time_s,clump_id,x_m,y_m,z_m,mass_kg\n");
    for r in rows {
        s.push_str(&format!("0,{},{:e},{:e},{:e},{:e}\n", r.id, r.com.x, r.com.y, r.com.z, r.mass));
    }
    std::fs::write(path, s).unwrap();
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-heap-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_run_folder_is_read_back_at_its_last_step() {
    let dir = tmp("folder");
    let bed = dimer_bed(true);
    write_vtu(&dir.join("particles_000000100.vtu"), 0.1, &bed.members[..10]);
    write_vtu(&dir.join("particles_000002000.vtu"), 0.25, &bed.members);
    write_table(&dir.join("clumps_000002000.csv"), &bed.clumps);
    std::fs::write(dir.join("particles_notastep.vtu"), b"junk").unwrap();
    let (read, vtu, table) = Bed::read_final(&dir).unwrap();
    assert!(vtu.ends_with("particles_000002000.vtu"));
    assert!(table.unwrap().ends_with("clumps_000002000.csv"));
    assert_eq!(read.time, 0.25);
    assert_eq!(read.members, bed.members);
    assert_eq!(read.clumps.len(), 1000);
    assert_eq!(read.clumps[7].com, bed.clumps[7].com);
    // a table of another step (fewer clumps) is refused, naming it
    write_table(&dir.join("short.csv"), &bed.clumps[..3]);
    let e = Bed::read(&vtu, Some(&dir.join("short.csv"))).unwrap_err();
    assert!(e.chain().any(|c| c.downcast_ref::<CgInputError>().is_some()));
    assert!(format!("{e:#}").contains("short.csv"), "{e:#}");
    // a truncated snapshot is refused, naming it
    let bytes = std::fs::read(&vtu).unwrap();
    let cut = dir.join("cut.vtu");
    std::fs::write(&cut, &bytes[..bytes.len() - 3000]).unwrap();
    let e = Bed::read(&cut, None).unwrap_err();
    assert!(e.chain().any(|c| c.downcast_ref::<CgInputError>().is_some()));
    assert!(format!("{e:#}").contains("cut.vtu"), "{e:#}");
    // a folder without snapshots
    let empty = tmp("empty");
    let e = Bed::read_final(&empty).unwrap_err();
    assert!(format!("{e:#}").contains("no particle snapshot"), "{e:#}");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&empty);
}
