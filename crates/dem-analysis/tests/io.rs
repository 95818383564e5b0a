#![allow(clippy::unwrap_used)]
//! Output files: VTI and VTU read back with the real VTK reader (python3 + `vtk`), CSV dumps
//! round trip, the fields CSV, the PNG profile, and `cg_from_files`.

mod common;

use common::random_snapshot;
use dem_analysis::{
    cg_from_config_file, compute_fields, time_averaged_fields, write_contact_network, write_fields_csv, write_fields_profile_png,
    write_fields_vti, CgConfig, Kernel, Snapshot, VtkFormat,
};
use std::path::PathBuf;
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-analysis-io-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs a python3 script that imports `vtk`; fails the test with a clear message when python3
/// or the `vtk` package is missing. Returns stdout.
fn python_vtk(script: &str) -> String {
    let out = Command::new("python3").arg("-c").arg(format!("import vtk\n{script}")).output();
    let out = match out {
        Ok(o) => o,
        Err(e) => panic!("python3 is required to read the VTK files back with the real VTK reader, but it cannot be run: {e}. Install python3 and `pip install vtk`."),
    };
    let err = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        if err.contains("No module named 'vtk'") {
            panic!(
                "the Python package `vtk` is required to read the VTK files back with the real VTK reader: `python3 -m pip install vtk`"
            );
        }
        panic!("python3 VTK reader failed:\n{err}");
    }
    String::from_utf8(out.stdout).unwrap()
}

fn fields_3d() -> dem_analysis::Fields {
    let snap = random_snapshot(300, 21);
    let mut cfg = CgConfig::new(Kernel::Lucy { cutoff: 1.5e-3 }, [5, 4, 6]);
    cfg.lo = Some([0.0, 0.0, -0.002]);
    cfg.hi = Some([0.01, 0.01, 0.012]);
    compute_fields(&snap, &cfg).unwrap()
}

#[test]
fn vti_reads_back_with_vtk_in_ascii_and_binary() {
    let f = fields_3d();
    let d = tmp("vti");
    // the densest cell and a cell with shear stress, to compare
    let c = (0..f.len()).max_by(|&a, &b| f.density[a].total_cmp(&f.density[b])).unwrap();
    let s = f.stress(c);
    for fmt in [VtkFormat::Ascii, VtkFormat::Binary] {
        let path = d.join(format!("f_{fmt:?}.vti"));
        write_fields_vti(&f, &path, fmt).unwrap();
        let out = python_vtk(&format!(
            r#"
r = vtk.vtkXMLImageDataReader()
r.SetFileName({path:?})
r.Update()
assert r.GetErrorCode() == 0, "reader error"
im = r.GetOutput()
print(*im.GetDimensions())
print(*im.GetSpacing())
print(*im.GetOrigin())
cd = im.GetCellData()
print(im.GetNumberOfCells(), cd.GetNumberOfArrays())
print(repr(cd.GetArray("density").GetValue({c})))
print(*[repr(cd.GetArray("stress").GetComponent({c}, k)) for k in range(9)])
print(repr(im.GetFieldData().GetArray("TimeValue").GetValue(0)))
"#,
            path = path.to_str().unwrap()
        ));
        let l: Vec<Vec<f64>> = out
            .lines()
            .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
            .collect();
        let g = &f.grid;
        let h = g.spacing();
        assert_eq!(l[0], vec![6.0, 5.0, 7.0], "{fmt:?}: dimensions (points) = cells + 1");
        for a in 0..3 {
            assert!((l[1][a] - h[a]).abs() <= 1e-15 * h[a], "{fmt:?}: spacing {:?} vs {h}", l[1]);
            assert!((l[2][a] - g.lo[a]).abs() <= 1e-15, "{fmt:?}: origin {:?}", l[2]);
        }
        assert_eq!(l[3], vec![120.0, 10.0], "{fmt:?}: cells and arrays");
        assert!(
            (l[4][0] - f.density[c]).abs() <= 1e-15 * f.density[c],
            "{fmt:?}: density {} vs {}",
            l[4][0],
            f.density[c]
        );
        for r in 0..3 {
            for col in 0..3 {
                let v = l[5][3 * r + col];
                assert!(
                    (v - s[(r, col)]).abs() <= 1e-15 * s.norm(),
                    "{fmt:?}: stress ({r},{col}) {v} vs {}",
                    s[(r, col)]
                );
            }
        }
        assert_eq!(l[6][0], 0.5);
        println!("{fmt:?}: VTK read dims {:?}, spacing {:?}, density[{c}] = {}", l[0], l[1], l[4][0]);
    }
}

#[test]
fn contact_network_vtu_reads_back_with_vtk() {
    let snap = random_snapshot(200, 4);
    let d = tmp("vtu");
    let n = snap.pairs.len() + snap.walls.len();
    for fmt in [VtkFormat::Ascii, VtkFormat::Binary] {
        let path = d.join(format!("c_{fmt:?}.vtu"));
        write_contact_network(&snap, &path, fmt).unwrap();
        let out = python_vtk(&format!(
            r#"
r = vtk.vtkXMLUnstructuredGridReader()
r.SetFileName({path:?})
r.Update()
g = r.GetOutput()
print(g.GetNumberOfPoints(), g.GetNumberOfCells(), g.GetCellType(0))
cd = g.GetCellData()
print(repr(cd.GetArray("force_magnitude").GetValue(0)), repr(cd.GetArray("force_magnitude").GetValue({last})))
print(cd.GetArray("kind").GetValue(0), cd.GetArray("kind").GetValue({last}), cd.GetArray("id_i").GetValue(0))
p = g.GetPoint(1)
print(repr(p[0]), repr(p[1]), repr(p[2]))
"#,
            path = path.to_str().unwrap(),
            last = n - 1
        ));
        let l: Vec<Vec<f64>> = out
            .lines()
            .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(l[0], vec![2.0 * n as f64, n as f64, 3.0], "{fmt:?}: points, cells, VTK_LINE");
        let f0 = snap.pairs[0].force.norm();
        let fl = snap.walls.last().unwrap().force.norm();
        assert!(
            (l[1][0] - f0).abs() <= 1e-15 * f0 && (l[1][1] - fl).abs() <= 1e-15 * fl,
            "{fmt:?}: |f| {:?}",
            l[1]
        );
        assert_eq!(l[2], vec![0.0, 1.0, snap.pairs[0].i as f64]);
        let xj = snap.pairs[0].xi - snap.branch(&snap.pairs[0]);
        for a in 0..3 {
            assert!(
                (l[3][a] - xj[a]).abs() <= 1e-15,
                "{fmt:?}: second point of line 0 {:?} vs {xj}",
                l[3]
            );
        }
    }
}

#[test]
fn csv_dumps_round_trip_bit_for_bit() {
    let snap = random_snapshot(150, 9);
    let d = tmp("csv");
    let (p, c) = (d.join("p.csv"), d.join("c.csv"));
    snap.write_csv(&p, &c).unwrap();
    let back = Snapshot::read_csv(&p, &c).unwrap();
    assert_eq!(back, snap);
    // a broken line is reported with its file and line
    std::fs::write(
        &c,
        "# time = 0.5\n# domain = 0 0 0 0.01 0.01 0.01 1 1 0\nkind,i,j,xi,yi,zi,xj,yj,zj,fx,fy,fz\npair,100,101,0,0,x,0,0,0,0,0,0\n",
    )
    .unwrap();
    let e = format!("{:#}", Snapshot::read_csv(&p, &c).unwrap_err());
    assert!(
        e.contains("c.csv:4") && e.contains("column `zi`") && e.contains("`x` is not a number"),
        "{e}"
    );
}

#[test]
fn fields_csv_and_png_profile() {
    let snap = random_snapshot(400, 13);
    let mut cfg = CgConfig::new(
        Kernel::Gaussian {
            width: 0.5e-3,
            cutoff_factor: 3.0,
        },
        [1, 1, 30],
    );
    cfg.average = [true, true, false];
    cfg.lo = Some([0.0, 0.0, -0.002]);
    cfg.hi = Some([0.01, 0.01, 0.012]);
    let f = compute_fields(&snap, &cfg).unwrap();
    let d = tmp("csvpng");
    let csv = d.join("f.csv");
    write_fields_csv(&f, &csv).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 30);
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    for (c, r) in rows.iter().enumerate() {
        assert_eq!(r[col("density")], f.density[c]);
        assert_eq!(r[col("sc_zz")], f.contact_stress[c][(2, 2)]);
        assert_eq!(r[col("s_xy")], f.stress(c)[(0, 1)]);
        assert_eq!(r[col("z")], f.grid.centre(c).z);
    }
    let png = d.join("p.png");
    write_fields_profile_png(&f, 2, &["sc_zz".into(), "s_xx".into()], &png).unwrap();
    let dec = png::Decoder::new(std::fs::File::open(&png).unwrap());
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (640, 480));
    let px = &buf[..info.buffer_size()];
    let blue = px.chunks(3).filter(|p| p == &[31, 119, 180]).count();
    let red = px.chunks(3).filter(|p| p == &[214, 39, 40]).count();
    let black = px.chunks(3).filter(|p| p == &[0, 0, 0]).count();
    println!("png: {blue} blue, {red} red, {black} black pixels");
    assert!(blue > 300 && red > 300, "both curves drawn: {blue} blue, {red} red pixels");
    assert!(black > 1500, "frame, ticks and labels drawn: {black} black pixels");
    assert!(write_fields_profile_png(&f, 2, &["nonsense".into()], &png).is_err());
}

#[test]
fn cg_from_files_matches_the_live_computation() {
    let s1 = random_snapshot(250, 31);
    let mut s2 = random_snapshot(250, 32);
    s2.time = 0.75;
    let d = tmp("files");
    s1.write_csv(&d.join("p1.csv"), &d.join("c1.csv")).unwrap();
    s2.write_csv(&d.join("p2.csv"), &d.join("c2.csv")).unwrap();
    let toml = r#"
[[snapshots]]
particles = "p1.csv"
contacts = "c1.csv"
[[snapshots]]
particles = "p2.csv"
contacts = "c2.csv"

[cg]
kernel = { type = "lucy", cutoff = 1.5e-3 }
cells = [1, 1, 20]
average = [true, true, false]
lo = [0.0, 0.0, -0.002]
hi = [0.01, 0.01, 0.012]

[output]
vti = "cg.vti"
csv = "cg.csv"
png = "cg.png"
png_quantities = ["s_zz", "density"]
format = "ascii"
"#;
    std::fs::write(d.join("cg.toml"), toml).unwrap();
    let f = cg_from_config_file(&d.join("cg.toml")).unwrap();
    let mut cfg = CgConfig::new(Kernel::Lucy { cutoff: 1.5e-3 }, [1, 1, 20]);
    cfg.average = [true, true, false];
    cfg.lo = Some([0.0, 0.0, -0.002]);
    cfg.hi = Some([0.01, 0.01, 0.012]);
    let live = time_averaged_fields(&[s1, s2], &cfg).unwrap();
    assert_eq!(f, live, "fields from the dump files differ from the live fields");
    for n in ["cg.vti", "cg.csv", "cg.png"] {
        assert!(std::fs::metadata(d.join(n)).unwrap().len() > 100, "{n} written");
    }
    std::fs::write(
        d.join("bad.toml"),
        "snapshots = []\n[cg]\nkernel = { type = \"lucy\", cutoff = 1e-3 }\nbogus = 1\n",
    )
    .unwrap();
    let e = format!("{:#}", cg_from_config_file(&d.join("bad.toml")).unwrap_err());
    assert!(e.contains("bogus"), "{e}");
}
