//! The output folder can't lose work: the manifest bounds what dem deletes, the lock keeps a
//! second runner out, an unfinished run is recognised, nothing non-finite is written, I/O
//! errors name their path, and corrupt checkpoints (truncated, lengths that overflow or exceed
//! the file) are refused with the path, never a panic or a huge allocation.
#![allow(clippy::unwrap_used)]

use dem_io::checkpoint;
use dem_io::outdir::{self, Manifest, OutLock};
use dem_io::run::{Outcome, Runner};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicUsize;

const SCENARIO: &str = r#"
gravity = [0.0, 0.0, -9.81]
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.008, 0.008, 0.01]
periodic = [true, true, false]
[[material]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.3
[[material]]
name = "floor"
youngs_modulus = inf
poisson_ratio = 0.3
[[interaction]]
materials = ["glass", "glass"]
law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.4 }
[[interaction]]
materials = ["glass", "floor"]
law = { type = "hertz_mindlin", restitution = 0.5, friction = 0.3 }
[[wall]]
type = "plane"
material = "floor"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[[particles]]
material = "glass"
lattice = { lo = [0.0, 0.0, 0.0], hi = [0.008, 0.008, 0.0021] }
radius = 0.001
velocity = [0.3, 0.0, 0.0]
[[stage]]
steps = 200
[output]
vtu_every = 100
checkpoint_every = 100
"#;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-io-outdir-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn runner(dir: &Path, out: &Path) -> Runner {
    dem_contact::link();
    dem_geometry::link();
    let path = dir.join("s.toml");
    std::fs::write(&path, SCENARIO).unwrap();
    let sc = dem_io::load(&path).unwrap_or_else(|e| panic!("{e}"));
    Runner::new(sc, &path, out).unwrap()
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    v.sort();
    v
}

#[test]
fn the_manifest_bounds_what_a_rerun_deletes() {
    let dir = tmp("manifest");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let user = ["a.tmp", "particles_7.vtu", "walls_old.vtu", "checkpoint.ckpt.bak"];
    for u in user {
        std::fs::write(out.join(u), u).unwrap();
    }
    let mut r = runner(&dir, &out);
    assert!(matches!(r.run(&AtomicUsize::new(0), &mut |_| {}).unwrap(), Outcome::Finished(_)));
    drop(r);
    let m = Manifest::load(&out).unwrap();
    let listed: Vec<&str> = m.files().collect();
    for f in [
        "particles_000000000.vtu",
        "particles_000000100.vtu",
        "particles_000000200.vtu",
        "walls_000000200.vtu",
        "series.csv",
    ] {
        assert!(listed.contains(&f), "{f} not in {listed:?}");
    }
    for u in user {
        assert!(!m.contains(u));
    }
    // a rerun deletes the listed files only
    std::fs::write(out.join("particles_000000100.vtu.tmp"), "half").unwrap();
    let r = runner(&dir, &out);
    drop(r);
    let now = names(&out);
    for u in user {
        assert_eq!(std::fs::read_to_string(out.join(u)).unwrap(), u);
    }
    assert!(
        !now.iter().any(|n| n == "particles_000000100.vtu" || n.ends_with(".vtu.tmp")),
        "{now:?}"
    );
    assert!(now.contains(&"particles_000000000.vtu".to_string()));
    assert!(!now.contains(&"dem.lock".to_string()), "lock removed on drop");
    // a user file with a name dem writes is refused, not replaced
    let out2 = dir.join("out2");
    std::fs::create_dir_all(&out2).unwrap();
    std::fs::write(out2.join("summary.json"), "mine").unwrap();
    dem_contact::link();
    let path = dir.join("s.toml");
    let sc = dem_io::load(&path).unwrap();
    let e = format!("{:#}", Runner::new(sc, &path, &out2).err().unwrap());
    assert!(e.contains("summary.json") && e.contains("not written by dem"), "{e}");
    assert_eq!(std::fs::read_to_string(out2.join("summary.json")).unwrap(), "mine");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_lock_keeps_a_second_runner_out_and_a_stale_one_is_taken_over() {
    let dir = tmp("lock");
    let out = dir.join("out");
    let r = runner(&dir, &out);
    let pid = std::fs::read_to_string(out.join(outdir::LOCK)).unwrap();
    assert_eq!(pid.trim(), std::process::id().to_string());
    let e = OutLock::acquire(&out).unwrap_err().to_string();
    assert!(
        e.contains(&out.display().to_string()) && e.contains(&format!("process {}", std::process::id())),
        "{e}"
    );
    assert!(outdir::check_lock(&out).is_err());
    drop(r);
    assert!(outdir::check_lock(&out).is_ok());
    // a lock of a process that does not exist is stale
    std::fs::write(out.join(outdir::LOCK), "999999999\n").unwrap();
    assert!(outdir::check_lock(&out).is_ok());
    let l = OutLock::acquire(&out).unwrap();
    assert_eq!(
        std::fs::read_to_string(out.join(outdir::LOCK)).unwrap().trim(),
        std::process::id().to_string()
    );
    drop(l);
    assert!(!out.join(outdir::LOCK).exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unfinished_run_is_recognised() {
    let dir = tmp("unfinished");
    let out = dir.join("out");
    let mut r = runner(&dir, &out);
    assert!(outdir::check_unfinished(&out).is_ok(), "no checkpoint yet");
    r.write_checkpoint(0.0).unwrap();
    let e = outdir::check_unfinished(&out).unwrap_err().to_string();
    let ck = out.join("checkpoint.ckpt");
    assert!(
        e.contains(&format!("dem resume {}", ck.display())) && e.contains("--force") && e.contains("step 0"),
        "{e}"
    );
    assert_eq!(checkpoint::peek(&ck).unwrap(), (0, 0.0));
    r.run(&AtomicUsize::new(0), &mut |_| {}).unwrap();
    drop(r);
    assert!(outdir::check_unfinished(&out).is_ok(), "a finished run");
    assert_eq!(checkpoint::peek(&ck).unwrap().0, 200);
    // an interrupted summary
    let s = std::fs::read_to_string(out.join("summary.json")).unwrap();
    std::fs::write(
        out.join("summary.json"),
        s.replace("\"interrupted\": false", "\"interrupted\": true"),
    )
    .unwrap();
    assert!(outdir::check_unfinished(&out).is_err());
    std::fs::remove_file(out.join("summary.json")).unwrap();
    assert!(outdir::check_unfinished(&out).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn nothing_non_finite_is_written() {
    let dir = tmp("finite");
    let out = dir.join("out");
    let mut r = runner(&dir, &out);
    r.write_checkpoint(0.0).unwrap();
    let good = std::fs::read(out.join("checkpoint.ckpt")).unwrap();
    let mut before = names(&out);
    before.retain(|n| n != "dem.lock");
    let id = r.scenario.sim.particles.id[3];
    r.scenario.sim.particles.vel[3].y = f64::NAN;
    let e = r.write_checkpoint(0.0).unwrap_err();
    let b = e.chain().find_map(|c| c.downcast_ref::<dem_core::BlowUp>()).expect("a BlowUp");
    assert_eq!(b.id, id);
    assert!(format!("{e:#}").contains("checkpoint.ckpt"), "{e:#}");
    assert_eq!(
        std::fs::read(out.join("checkpoint.ckpt")).unwrap(),
        good,
        "the last good checkpoint is kept"
    );
    let p = out.join("x.vtu");
    let e = dem_io::vtu::write_particles_vtu(&p, &r.scenario.sim).unwrap_err().to_string();
    assert!(
        e.contains("velocity") && e.contains(&format!("particle id {id}")) && e.contains("x.vtu"),
        "{e}"
    );
    assert!(!p.exists());
    // the run stops before writing anything
    let e = r.run(&AtomicUsize::new(0), &mut |_| {}).unwrap_err();
    assert!(e.chain().any(|c| c.downcast_ref::<dem_core::BlowUp>().is_some()), "{e:#}");
    drop(r);
    // no new file but the summary, which records why the run stopped
    let mut after = names(&out);
    after.retain(|n| n != "summary.json");
    assert_eq!(after, before, "no new file");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"failed\"") && summary.contains("blow-up"), "{summary}");
    assert_eq!(std::fs::read(out.join("checkpoint.ckpt")).unwrap(), good);
    let csv = std::fs::read_to_string(out.join("series.csv")).unwrap();
    assert!(!csv.contains("NaN") && !csv.contains("inf"), "{csv}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn io_errors_name_the_path() {
    let dir = tmp("io");
    let p = dir.join("missing").join("f.vtu");
    let e = dem_io::write_atomic(&p, b"x").unwrap_err().to_string();
    assert!(e.contains(&format!("cannot write {}", p.display())), "{e}");
    let e = format!("{:#}", checkpoint::read(&dir.join("none.ckpt")).unwrap_err());
    assert!(e.contains("none.ckpt") && e.contains("cannot read"), "{e}");
    let e = format!("{:#}", checkpoint::read(&dir).unwrap_err());
    assert!(e.contains(&dir.display().to_string()), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn fnv(bytes: &[u8]) -> u64 {
    let mut h = dem_core::hash::StateHasher::default();
    for c in bytes.chunks(8) {
        let mut w = [0u8; 8];
        w[..c.len()].copy_from_slice(c);
        h.word(u64::from_le_bytes(w));
    }
    h.word(bytes.len() as u64);
    h.finish()
}

#[test]
fn corrupt_checkpoints_are_refused_without_panic_or_huge_allocation() {
    let dir = tmp("corrupt");
    let out = dir.join("out");
    let mut r = runner(&dir, &out);
    r.write_checkpoint(0.0).unwrap();
    drop(r);
    let good = std::fs::read(out.join("checkpoint.ckpt")).unwrap();
    assert!(checkpoint::from_bytes("ok", &good).is_ok());
    // every truncation
    for cut in (0..good.len()).step_by(37).chain([good.len() - 1]) {
        let e = checkpoint::from_bytes("t.ckpt", &good[..cut]).unwrap_err().to_string();
        assert!(e.starts_with("t.ckpt: "), "{e}");
    }
    // lengths that overflow or exceed the file, through the file reader and peek
    for len in [u64::MAX, u64::MAX - 31, u64::MAX - 16, 1 << 62, good.len() as u64] {
        let mut b = good.clone();
        b[16..24].copy_from_slice(&len.to_le_bytes());
        let p = dir.join("len.ckpt");
        std::fs::write(&p, &b).unwrap();
        let e = format!("{:#}", checkpoint::read(&p).unwrap_err());
        assert!(e.contains("len.ckpt") && e.contains("truncated or corrupt"), "{e}");
        assert!(checkpoint::peek(&p).is_err());
    }
    // a checksum-valid payload whose first string claims 2^62 bytes
    let mut b = good.clone();
    let n = b.len();
    b[24..32].copy_from_slice(&(1u64 << 62).to_le_bytes());
    let sum = fnv(&b[24..n - 8]);
    b[n - 8..].copy_from_slice(&sum.to_le_bytes());
    let e = checkpoint::from_bytes("big.ckpt", &b).unwrap_err().to_string();
    assert!(e.contains("big.ckpt") && e.contains("cannot decode"), "{e}");
    let p = dir.join("big.ckpt");
    std::fs::write(&p, &b).unwrap();
    assert!(checkpoint::peek(&p).unwrap_err().to_string().contains("runs past"));
    let _ = std::fs::remove_dir_all(&dir);
}
