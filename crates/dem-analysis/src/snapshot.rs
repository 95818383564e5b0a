//! What coarse-graining needs from one instant of a run: particles, pair contacts, wall
//! contacts and the box. Built from a live [`Simulation`] or read back from CSV dumps, so fields
//! can be computed during a run or afterwards from output files, with identical results.
//!
//! CSV dumps (one pair of files per snapshot) start with `#` comment lines holding the time and
//! the box, then a header row:
//!
//! * particles: `id,x,y,z,vx,vy,vz,radius,mass` (m, m/s, m, kg);
//! * contacts: `kind,i,j,xi,yi,zi,xj,yj,zj,fx,fy,fz`, where `kind` is `pair` (i, j particle
//!   ids, positions of both centres, force on i from j, N; j receives −f) or `wall` (i the
//!   particle id, j the wall index, (xi, yi, zi) the particle centre, (xj, yj, zj) the contact
//!   point, f the force on the particle from the wall, N).
//!
//! Numbers are written with Rust's shortest round-trip formatting, so a dump reads back bit for
//! bit.

use crate::validate::CgInputError;
use anyhow::Context;
use dem_core::{Domain, Simulation, Vec3};
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

/// One particle of a snapshot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParticleRecord {
    /// Stable id.
    pub id: u64,
    /// Centre (m).
    pub pos: Vec3,
    /// Velocity (m/s).
    pub vel: Vec3,
    /// Radius (m).
    pub radius: f64,
    /// Mass (kg); particles of infinite mass (fixed) are left out of the fields.
    pub mass: f64,
}

/// One particle-particle contact: the force on particle `i` from particle `j` (N); `j`
/// receives `−force`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairRecord {
    /// Stable id of i.
    pub i: u64,
    /// Stable id of j.
    pub j: u64,
    /// Centre of i (m).
    pub xi: Vec3,
    /// Centre of j (m), as stored (the branch uses the minimum image on periodic axes).
    pub xj: Vec3,
    /// Force on i from j (N).
    pub force: Vec3,
}

/// One particle-wall contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallRecord {
    /// Wall index in the simulation.
    pub wall: u32,
    /// Stable id of the particle.
    pub id: u64,
    /// Particle centre (m).
    pub x: Vec3,
    /// Contact point on the wall surface (m).
    pub point: Vec3,
    /// Force on the particle from the wall (N).
    pub force: Vec3,
}

/// One instant of a run, as coarse-graining sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// Simulated time (s).
    pub time: f64,
    /// The box (periodic axes matter for branches and kernel images).
    pub domain: Domain,
    /// Particles.
    pub particles: Vec<ParticleRecord>,
    /// Pair contacts with a non-zero force.
    pub pairs: Vec<PairRecord>,
    /// Wall contacts with a non-zero force.
    pub walls: Vec<WallRecord>,
}

impl Snapshot {
    /// Takes the particles and the last force pass of a live simulation: every neighbour pair
    /// with a non-zero force (contact or adhesive range) and every wall contact with a non-zero
    /// force. Bond forces (force hooks) are not included. The simulation must record pair
    /// forces ([`Simulation::record_pair_forces`]) and have had a force pass since its last
    /// neighbour rebuild; otherwise an error says so.
    pub fn from_simulation(sim: &Simulation) -> anyhow::Result<Self> {
        let p = &sim.particles;
        let particles = (0..p.len())
            .map(|k| ParticleRecord {
                id: p.id[k],
                pos: p.pos[k],
                vel: p.vel[k],
                radius: p.radius[k],
                mass: p.mass[k],
            })
            .collect();
        let (list, out) = sim.pair_list().ok_or_else(|| {
            anyhow::anyhow!(
                "snapshot: the simulation has no recorded pair forces; set `record_pair_forces = true` \
                 on it and take a step before taking a snapshot"
            )
        })?;
        let pairs = list
            .iter()
            .zip(out)
            .filter(|(_, o)| o.active())
            .map(|(pr, o)| {
                let (i, j) = (pr[0] as usize, pr[1] as usize);
                PairRecord {
                    i: p.id[i],
                    j: p.id[j],
                    xi: p.pos[i],
                    xj: p.pos[j],
                    force: o.f,
                }
            })
            .collect();
        let walls = sim
            .wall_contact_forces()
            .into_iter()
            .map(|(w, k, f, c)| WallRecord {
                wall: w,
                id: p.id[k as usize],
                x: p.pos[k as usize],
                point: c,
                force: f,
            })
            .collect();
        Ok(Snapshot {
            time: sim.time,
            domain: sim.domain.clone(),
            particles,
            pairs,
            walls,
        })
    }

    /// Branch vector rᵢ − rⱼ of a pair (m), minimum image on periodic axes.
    pub fn branch(&self, c: &PairRecord) -> Vec3 {
        let len = self.domain.lengths();
        let inv = Vec3::new(1.0 / len.x, 1.0 / len.y, 1.0 / len.z);
        self.domain.min_image(c.xi - c.xj, &len, &inv)
    }

    /// The contact virial Σ f ⊗ b (N·m): pairs with b = rᵢ − rⱼ (minimum image), walls with
    /// b = particle centre − contact point. Entry (r, c) is f_r b_c. Divided by a volume it is
    /// the mean contact stress (Pa, compressive positive).
    pub fn contact_virial(&self) -> nalgebra::Matrix3<f64> {
        let mut s = nalgebra::Matrix3::zeros();
        for c in &self.pairs {
            s += c.force * self.branch(c).transpose();
        }
        for w in &self.walls {
            s += w.force * (w.x - w.point).transpose();
        }
        s
    }

    /// Total mass of the particles of finite mass (kg).
    pub fn total_mass(&self) -> f64 {
        self.particles.iter().filter(|p| p.mass.is_finite()).map(|p| p.mass).sum()
    }

    fn header(&self) -> String {
        let d = &self.domain;
        format!(
            "# time = {}\n# domain = {} {} {} {} {} {} {} {} {}\n",
            self.time, d.lo.x, d.lo.y, d.lo.z, d.hi.x, d.hi.y, d.hi.z, d.periodic[0] as u8, d.periodic[1] as u8, d.periodic[2] as u8
        )
    }

    /// Writes the particle dump (see the module docs).
    pub fn write_particles_csv(&self, path: &Path) -> anyhow::Result<()> {
        let mut s = self.header();
        s.push_str("id,x,y,z,vx,vy,vz,radius,mass\n");
        for p in &self.particles {
            s.push_str(&format!(
                "{},{},{},{},{},{},{},{},{}\n",
                p.id, p.pos.x, p.pos.y, p.pos.z, p.vel.x, p.vel.y, p.vel.z, p.radius, p.mass
            ));
        }
        std::fs::write(path, s).with_context(|| format!("{}: cannot write the particle dump", path.display()))
    }

    /// Writes the contact dump (see the module docs).
    pub fn write_contacts_csv(&self, path: &Path) -> anyhow::Result<()> {
        let f = std::fs::File::create(path).with_context(|| format!("{}: cannot create the contact dump", path.display()))?;
        let mut w = std::io::BufWriter::new(f);
        w.write_all(self.header().as_bytes())?;
        writeln!(w, "kind,i,j,xi,yi,zi,xj,yj,zj,fx,fy,fz")?;
        for c in &self.pairs {
            writeln!(
                w,
                "pair,{},{},{},{},{},{},{},{},{},{},{}",
                c.i, c.j, c.xi.x, c.xi.y, c.xi.z, c.xj.x, c.xj.y, c.xj.z, c.force.x, c.force.y, c.force.z
            )?;
        }
        for c in &self.walls {
            writeln!(
                w,
                "wall,{},{},{},{},{},{},{},{},{},{},{}",
                c.id, c.wall, c.x.x, c.x.y, c.x.z, c.point.x, c.point.y, c.point.z, c.force.x, c.force.y, c.force.z
            )?;
        }
        w.flush()
            .with_context(|| format!("{}: cannot write the contact dump", path.display()))
    }

    /// Writes both dumps.
    pub fn write_csv(&self, particles: &Path, contacts: &Path) -> anyhow::Result<()> {
        self.write_particles_csv(particles)?;
        self.write_contacts_csv(contacts)
    }

    /// Reads a snapshot back from a particle dump and a contact dump written by
    /// [`write_csv`](Self::write_csv) (time and box from the particle dump).
    ///
    /// Strict: every error is a [`CgInputError`] naming the file, the line and the column, and
    /// what is allowed. Refused: a missing or malformed `# time` / `# domain` line (time
    /// finite, box finite with lo < hi, periodic flags 0 or 1), a contact dump whose header
    /// differs from the particle dump's, a wrong header row or field count, numbers that do not
    /// parse, non-finite positions, velocities, contact points or forces, a radius that is not
    /// finite and > 0, a mass that is not > 0 (`inf`, a fixed particle, is allowed: it is left
    /// out of the fields), duplicate particle ids, contacts naming a particle id that is not in
    /// the particle dump, a pair of a particle with itself, a wall index above 2³² − 1, and a
    /// file whose reading would exceed the memory limit.
    pub fn read_csv(particles: &Path, contacts: &Path) -> anyhow::Result<Self> {
        let ptext = read_dump(particles, "particle dump")?;
        let ctext = read_dump(contacts, "contact dump")?;
        let (time, domain) = match parse_header(&ptext, particles)? {
            (Some(t), Some(d)) => (t, d),
            _ => {
                return Err(bad(format!(
                    "{}: missing `# time = ...` or `# domain = ...` header line",
                    particles.display()
                )))
            }
        };
        if let (Some(t), Some(d)) = parse_header(&ctext, contacts)? {
            if t != time || d != domain {
                return Err(bad(format!(
                    "{}: its header (time {t} s, box {:?}..{:?}) differs from that of the particle dump {} (time {time} s, box {:?}..{:?}); \
                     the two dumps of a snapshot must come from the same instant",
                    contacts.display(),
                    d.lo.as_slice(),
                    d.hi.as_slice(),
                    particles.display(),
                    domain.lo.as_slice(),
                    domain.hi.as_slice()
                )));
            }
        }
        let mut snap = Snapshot {
            time,
            domain,
            particles: Vec::new(),
            pairs: Vec::new(),
            walls: Vec::new(),
        };
        let mut ids: HashMap<u64, usize> = HashMap::new();
        for row in Rows::new(&ptext, &PARTICLE_COLUMNS, particles)? {
            let n = row?;
            let id = n.int(0)?;
            let rec = ParticleRecord {
                id,
                pos: n.finite_vec(1)?,
                vel: n.finite_vec(4)?,
                radius: n.radius(7)?,
                mass: n.mass(8)?,
            };
            if let Some(first) = ids.insert(id, n.ln) {
                return Err(bad(format!(
                    "{}:{}: column `id`: particle id {id} already given on line {first}; allowed: each id once",
                    particles.display(),
                    n.ln
                )));
            }
            snap.particles.push(rec);
        }
        for row in Rows::new(&ctext, &CONTACT_COLUMNS, contacts)? {
            let n = row?;
            let known = |k: usize| -> anyhow::Result<u64> {
                let id = n.int(k)?;
                if !ids.contains_key(&id) {
                    return Err(bad(format!(
                        "{}:{}: column `{}`: particle id {id} is not in the particle dump {}",
                        contacts.display(),
                        n.ln,
                        n.cols[k],
                        particles.display()
                    )));
                }
                Ok(id)
            };
            match n.f[0].trim() {
                "pair" => {
                    let (i, j) = (known(1)?, known(2)?);
                    if i == j {
                        return Err(bad(format!(
                            "{}:{}: a pair contact of particle {i} with itself; allowed: i ≠ j",
                            contacts.display(),
                            n.ln
                        )));
                    }
                    snap.pairs.push(PairRecord {
                        i,
                        j,
                        xi: n.finite_vec(3)?,
                        xj: n.finite_vec(6)?,
                        force: n.finite_vec(9)?,
                    })
                }
                "wall" => snap.walls.push(WallRecord {
                    id: known(1)?,
                    wall: n.wall(2)?,
                    x: n.finite_vec(3)?,
                    point: n.finite_vec(6)?,
                    force: n.finite_vec(9)?,
                }),
                other => {
                    return Err(bad(format!(
                        "{}:{}: column `kind`: contact kind `{other}`; allowed: pair, wall",
                        contacts.display(),
                        n.ln
                    )))
                }
            }
        }
        Ok(snap)
    }
}

/// Columns of the particle dump.
const PARTICLE_COLUMNS: [&str; 9] = ["id", "x", "y", "z", "vx", "vy", "vz", "radius", "mass"];
/// Columns of the contact dump.
const CONTACT_COLUMNS: [&str; 12] = ["kind", "i", "j", "xi", "yi", "zi", "xj", "yj", "zj", "fx", "fy", "fz"];

/// A [`CgInputError`] as an `anyhow` error.
fn bad(msg: String) -> anyhow::Error {
    anyhow::Error::new(CgInputError(msg))
}

/// Reads a dump file, after checking that its text fits in the memory limit (the text and
/// the records take about twice the file size).
fn read_dump(path: &Path, what: &str) -> anyhow::Result<String> {
    let len = std::fs::metadata(path)
        .map_err(|e| bad(format!("{}: cannot read the {what}: {e}", path.display())))?
        .len();
    dem_core::guard::check_memory(format!("reading the {what} {} ({len} bytes)", path.display()), 2.0 * len as f64)?;
    std::fs::read_to_string(path).map_err(|e| bad(format!("{}: cannot read the {what}: {e}", path.display())))
}

/// One data row: its fields, 1-based line number, file and column names.
struct Nums<'a> {
    f: Vec<&'a str>,
    ln: usize,
    path: &'a Path,
    cols: &'static [&'static str],
}

impl Nums<'_> {
    fn fail(&self, k: usize, what: &str) -> anyhow::Error {
        bad(format!(
            "{}:{}: column `{}`: `{}` {what}",
            self.path.display(),
            self.ln,
            self.cols[k],
            self.f[k].trim()
        ))
    }
    fn num(&self, k: usize) -> anyhow::Result<f64> {
        self.f[k].trim().parse::<f64>().map_err(|_| self.fail(k, "is not a number"))
    }
    fn int(&self, k: usize) -> anyhow::Result<u64> {
        self.f[k]
            .trim()
            .parse::<u64>()
            .map_err(|_| self.fail(k, "is not an id; allowed: an integer from 0 to 2^64 − 1"))
    }
    fn wall(&self, k: usize) -> anyhow::Result<u32> {
        self.f[k]
            .trim()
            .parse::<u32>()
            .map_err(|_| self.fail(k, "is not a wall index; allowed: an integer from 0 to 2^32 − 1"))
    }
    fn finite(&self, k: usize) -> anyhow::Result<f64> {
        let x = self.num(k)?;
        if !x.is_finite() {
            return Err(self.fail(k, "is not finite; allowed: a finite number"));
        }
        Ok(x)
    }
    fn finite_vec(&self, k: usize) -> anyhow::Result<Vec3> {
        Ok(Vec3::new(self.finite(k)?, self.finite(k + 1)?, self.finite(k + 2)?))
    }
    fn radius(&self, k: usize) -> anyhow::Result<f64> {
        let x = self.num(k)?;
        if !(x.is_finite() && x > 0.0) {
            return Err(self.fail(k, "is not a radius; allowed: a finite number > 0 (m)"));
        }
        Ok(x)
    }
    fn mass(&self, k: usize) -> anyhow::Result<f64> {
        let x = self.num(k)?;
        if x.is_nan() || x <= 0.0 {
            return Err(self.fail(k, "is not a mass; allowed: a number > 0 (kg), or inf for a fixed particle"));
        }
        Ok(x)
    }
}

/// The data rows after the comment lines and the header row, each with the expected number of
/// fields (an iterator, so a large dump is not split into a second copy).
struct Rows<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    cols: &'static [&'static str],
    path: &'a Path,
}

impl<'a> Rows<'a> {
    /// Finds the header row (the first line that is neither empty nor a `#` comment).
    fn new(text: &'a str, cols: &'static [&'static str], path: &'a Path) -> anyhow::Result<Self> {
        let header = cols.join(",");
        let mut lines = text.lines().enumerate();
        for (k, line) in lines.by_ref() {
            let l = line.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            if l != header {
                return Err(bad(format!(
                    "{}:{}: expected the header `{header}`, found `{l}`",
                    path.display(),
                    k + 1
                )));
            }
            return Ok(Rows { lines, cols, path });
        }
        Err(bad(format!("{}: no header row `{header}`", path.display())))
    }
}

impl<'a> Iterator for Rows<'a> {
    type Item = anyhow::Result<Nums<'a>>;
    fn next(&mut self) -> Option<Self::Item> {
        for (k, line) in self.lines.by_ref() {
            let l = line.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let f: Vec<&str> = l.split(',').collect();
            if f.len() != self.cols.len() {
                return Some(Err(bad(format!(
                    "{}:{}: expected {} fields `{}`, found {}",
                    self.path.display(),
                    k + 1,
                    self.cols.len(),
                    self.cols.join(","),
                    f.len()
                ))));
            }
            return Some(Ok(Nums {
                f,
                ln: k + 1,
                path: self.path,
                cols: self.cols,
            }));
        }
        None
    }
}

/// The `# time = t` and `# domain = lox loy loz hix hiy hiz px py pz` lines of the leading
/// comment block, each `None` when absent; malformed values are refused.
fn parse_header(text: &str, path: &Path) -> anyhow::Result<(Option<f64>, Option<Domain>)> {
    let mut time = None;
    let mut domain = None;
    for (k, line) in text.lines().enumerate() {
        let Some(c) = line.trim().strip_prefix('#') else {
            break;
        };
        let Some((key, val)) = c.split_once('=') else {
            continue;
        };
        let at = || format!("{}:{}: `# {}` line", path.display(), k + 1, key.trim());
        match key.trim() {
            "time" => {
                let t = val.trim().parse::<f64>().ok().filter(|t| t.is_finite());
                let Some(t) = t else {
                    return Err(bad(format!(
                        "{}: `{}` is not a time; allowed: a finite number (s)",
                        at(),
                        val.trim()
                    )));
                };
                time = Some(t);
            }
            "domain" => {
                let v: Option<Vec<f64>> = val.split_whitespace().map(|x| x.parse::<f64>().ok()).collect();
                let v = match v {
                    Some(v) if v.len() == 9 => v,
                    _ => {
                        return Err(bad(format!(
                            "{}: `{}`; allowed: nine numbers `lox loy loz hix hiy hiz px py pz` (m; periodic flags 0 or 1)",
                            at(),
                            val.trim()
                        )))
                    }
                };
                if v[6..].iter().any(|&p| p != 0.0 && p != 1.0) {
                    return Err(bad(format!("{}: periodic flags {:?}; allowed: 0 or 1", at(), &v[6..])));
                }
                let d = Domain::new(
                    Vec3::new(v[0], v[1], v[2]),
                    Vec3::new(v[3], v[4], v[5]),
                    [v[6] != 0.0, v[7] != 0.0, v[8] != 0.0],
                );
                if v[..6].iter().any(|x| !x.is_finite()) {
                    return Err(bad(format!("{}: the box corners must be finite (m)", at())));
                }
                d.validate().map_err(|e| bad(format!("{}: {e}", at())))?;
                domain = Some(d);
            }
            _ => {}
        }
    }
    Ok((time, domain))
}
