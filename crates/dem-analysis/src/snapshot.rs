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

use anyhow::{bail, Context};
use dem_core::{Domain, Simulation, Vec3};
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
    pub fn read_csv(particles: &Path, contacts: &Path) -> anyhow::Result<Self> {
        let ptext =
            std::fs::read_to_string(particles).with_context(|| format!("{}: cannot read the particle dump", particles.display()))?;
        let ctext = std::fs::read_to_string(contacts).with_context(|| format!("{}: cannot read the contact dump", contacts.display()))?;
        let (time, domain) = parse_header(&ptext, particles)?;
        let mut snap = Snapshot {
            time,
            domain,
            particles: Vec::new(),
            pairs: Vec::new(),
            walls: Vec::new(),
        };
        for (ln, f) in rows(&ptext, "id,x,y,z,vx,vy,vz,radius,mass", particles)? {
            let n = Nums {
                f: &f,
                ln,
                path: particles,
            };
            if f.len() != 9 {
                bail!(
                    "{}:{}: expected 9 fields `id,x,y,z,vx,vy,vz,radius,mass`, found {}",
                    particles.display(),
                    ln,
                    f.len()
                );
            }
            snap.particles.push(ParticleRecord {
                id: n.int(0)?,
                pos: n.vec(1)?,
                vel: n.vec(4)?,
                radius: n.num(7)?,
                mass: n.num(8)?,
            });
        }
        for (ln, f) in rows(&ctext, "kind,i,j,xi,yi,zi,xj,yj,zj,fx,fy,fz", contacts)? {
            let n = Nums { f: &f, ln, path: contacts };
            if f.len() != 12 {
                bail!(
                    "{}:{}: expected 12 fields `kind,i,j,xi,yi,zi,xj,yj,zj,fx,fy,fz`, found {}",
                    contacts.display(),
                    ln,
                    f.len()
                );
            }
            match f[0] {
                "pair" => snap.pairs.push(PairRecord {
                    i: n.int(1)?,
                    j: n.int(2)?,
                    xi: n.vec(3)?,
                    xj: n.vec(6)?,
                    force: n.vec(9)?,
                }),
                "wall" => snap.walls.push(WallRecord {
                    id: n.int(1)?,
                    wall: n.int(2)? as u32,
                    x: n.vec(3)?,
                    point: n.vec(6)?,
                    force: n.vec(9)?,
                }),
                other => bail!("{}:{}: contact kind `{other}`; allowed: pair, wall", contacts.display(), ln),
            }
        }
        Ok(snap)
    }
}

struct Nums<'a> {
    f: &'a [&'a str],
    ln: usize,
    path: &'a Path,
}

impl Nums<'_> {
    fn num(&self, k: usize) -> anyhow::Result<f64> {
        self.f[k]
            .trim()
            .parse::<f64>()
            .with_context(|| format!("{}:{}: `{}` is not a number", self.path.display(), self.ln, self.f[k]))
    }
    fn int(&self, k: usize) -> anyhow::Result<u64> {
        self.f[k]
            .trim()
            .parse::<u64>()
            .with_context(|| format!("{}:{}: `{}` is not an id", self.path.display(), self.ln, self.f[k]))
    }
    fn vec(&self, k: usize) -> anyhow::Result<Vec3> {
        Ok(Vec3::new(self.num(k)?, self.num(k + 1)?, self.num(k + 2)?))
    }
}

/// Data rows (1-based line number, fields) after the comment lines and the header row.
fn rows<'a>(text: &'a str, header: &str, path: &Path) -> anyhow::Result<Vec<(usize, Vec<&'a str>)>> {
    let mut out = Vec::new();
    let mut seen_header = false;
    for (k, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        if !seen_header {
            if l != header {
                bail!("{}:{}: expected the header `{header}`, found `{l}`", path.display(), k + 1);
            }
            seen_header = true;
            continue;
        }
        out.push((k + 1, l.split(',').collect()));
    }
    if !seen_header {
        bail!("{}: no header row `{header}`", path.display());
    }
    Ok(out)
}

fn parse_header(text: &str, path: &Path) -> anyhow::Result<(f64, Domain)> {
    let mut time = None;
    let mut domain = None;
    for (k, line) in text.lines().enumerate() {
        let Some(c) = line.trim().strip_prefix('#') else {
            break;
        };
        let Some((key, val)) = c.split_once('=') else {
            continue;
        };
        let bad = || format!("{}:{}: bad `{}` line", path.display(), k + 1, key.trim());
        match key.trim() {
            "time" => time = Some(val.trim().parse::<f64>().with_context(bad)?),
            "domain" => {
                let v: Vec<f64> = val
                    .split_whitespace()
                    .map(|x| x.parse::<f64>())
                    .collect::<Result<_, _>>()
                    .with_context(bad)?;
                if v.len() != 9 {
                    bail!("{}: expected `# domain = lox loy loz hix hiy hiz px py pz`", bad());
                }
                domain = Some(Domain::new(
                    Vec3::new(v[0], v[1], v[2]),
                    Vec3::new(v[3], v[4], v[5]),
                    [v[6] != 0.0, v[7] != 0.0, v[8] != 0.0],
                ));
            }
            _ => {}
        }
    }
    match (time, domain) {
        (Some(t), Some(d)) => Ok((t, d)),
        _ => bail!("{}: missing `# time = ...` or `# domain = ...` header line", path.display()),
    }
}
