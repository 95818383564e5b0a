//! `dem` on several processes: [`dem_core::comm::Comm`] on MPI (Open MPI through the `mpi`
//! crate, rsmpi 0.8), behind this crate's `mpi` feature.
//!
//! - [`start`] gives the job's communicator: with the feature and under an MPI launcher
//!   (`mpirun -np N dem …`), MPI's world communicator; otherwise [`SerialComm`]. A binary built
//!   without the feature but started as one of several copies is refused with the reason (every
//!   copy would run the whole job and write the same files).
//! - Only the main thread calls MPI (`MPI_THREAD_FUNNELED`); rayon threads never do.
//! - With MPI, a panic on any rank prints the rank and the message, then aborts the whole job
//!   (`MPI_Abort`), so that no rank is left waiting in a collective.
//!
//! Units: none (bytes and ranks).

use dem_core::comm::{launched_processes, Comm, SerialComm};

/// The job's communicator and, with MPI, what keeps MPI initialised: MPI is finalised when it
/// is dropped, so hold it until the job ends.
pub enum Job {
    /// One process.
    Serial(SerialComm),
    /// Several processes through MPI.
    #[cfg(feature = "mpi")]
    Mpi(mpi_comm::MpiComm),
}

impl Job {
    /// The communicator.
    pub fn comm(&self) -> &dyn Comm {
        match self {
            Job::Serial(c) => c,
            #[cfg(feature = "mpi")]
            Job::Mpi(c) => c,
        }
    }
}

/// True when this build can run on several processes (the `mpi` feature).
pub const WITH_MPI: bool = cfg!(feature = "mpi");

/// The communicator of this job: MPI's world when built with the `mpi` feature and started by
/// an MPI launcher, the serial one otherwise. Errors when several processes were launched but
/// this binary cannot talk to them (built without the feature), or MPI fails to start.
pub fn start() -> anyhow::Result<Job> {
    let launched = launched_processes();
    #[cfg(feature = "mpi")]
    if launched > 1 || std::env::var_os("OMPI_COMM_WORLD_RANK").is_some() || std::env::var_os("PMI_RANK").is_some() {
        return Ok(Job::Mpi(mpi_comm::MpiComm::init()?));
    }
    if launched > 1 {
        anyhow::bail!(
            "started as one of {launched} processes (mpirun), but this dem was built without MPI, so every process \
             would run the whole job and write the same files; build it with `cargo build --release -p dem-cli \
             --features mpi` or run it without mpirun"
        );
    }
    Ok(Job::Serial(SerialComm))
}

#[cfg(feature = "mpi")]
mod mpi_comm {
    use dem_core::comm::Comm;
    use mpi::datatype::PartitionMut;
    use mpi::topology::{Communicator, SimpleCommunicator};
    use mpi::traits::*;

    /// MPI's world communicator, with the universe that keeps MPI initialised.
    pub struct MpiComm {
        world: SimpleCommunicator,
        rank: usize,
        size: usize,
        _universe: mpi::environment::Universe,
    }

    impl MpiComm {
        /// Initialises MPI (threading level `Funneled`: only the main thread calls MPI) and
        /// installs the panic hook that aborts the job.
        pub fn init() -> anyhow::Result<Self> {
            let (universe, _level) = mpi::initialize_with_threading(mpi::Threading::Funneled)
                .ok_or_else(|| anyhow::anyhow!("MPI could not be initialised (or was initialised twice)"))?;
            let world = universe.world();
            let (rank, size) = (world.rank() as usize, world.size() as usize);
            let default = std::panic::take_hook();
            std::panic::set_hook(Box::new(move |info| {
                eprintln!("dem: rank {rank} of {size} panicked; aborting every rank of the job");
                default(info);
                SimpleCommunicator::world().abort(70);
            }));
            Ok(Self {
                world,
                rank,
                size,
                _universe: universe,
            })
        }
    }

    /// A byte count as MPI's `int`; above its range is an error, never a wrap.
    fn count(n: usize) -> anyhow::Result<i32> {
        i32::try_from(n).map_err(|_| anyhow::anyhow!("a message of {n} bytes is above MPI's limit of {} bytes", i32::MAX))
    }

    /// [`count`] where only this rank knows the number: a failure ends the whole job (the
    /// other ranks are already in the collective and would wait for ever).
    fn count_or_abort(world: &SimpleCommunicator, n: usize) -> i32 {
        count(n).unwrap_or_else(|e| {
            eprintln!("dem: rank {}: {e}; aborting every rank of the job", world.rank());
            world.abort(71)
        })
    }

    impl Comm for MpiComm {
        fn rank(&self) -> usize {
            self.rank
        }
        fn size(&self) -> usize {
            self.size
        }
        fn broadcast(&self, root: usize, bytes: &mut Vec<u8>) -> anyhow::Result<()> {
            anyhow::ensure!(root < self.size, "broadcast from rank {root} of {}", self.size);
            let p = self.world.process_at_rank(root as i32);
            // the length first (every rank then checks the same number), then the payload
            let mut n = if self.rank == root { bytes.len() as u64 } else { 0 };
            p.broadcast_into(&mut n);
            count(n as usize)?;
            if self.rank != root {
                bytes.clear();
                bytes.resize(n as usize, 0);
            }
            if n > 0 {
                p.broadcast_into(&mut bytes[..]);
            }
            Ok(())
        }
        fn gather(&self, root: usize, bytes: &[u8]) -> anyhow::Result<Option<Vec<Vec<u8>>>> {
            anyhow::ensure!(root < self.size, "gather to rank {root} of {}", self.size);
            let p = self.world.process_at_rank(root as i32);
            // one leading byte, so that no rank sends an empty buffer (Open MPI refuses the
            // dangling pointer of an empty slice)
            let mut send = Vec::with_capacity(bytes.len() + 1);
            send.push(0u8);
            send.extend_from_slice(bytes);
            let mine = count_or_abort(&self.world, send.len());
            if self.rank != root {
                p.gather_into(&mine);
                p.gather_varcount_into(&send[..]);
                return Ok(None);
            }
            let mut counts = vec![0i32; self.size];
            p.gather_into_root(&mine, &mut counts[..]);
            let mut displs = Vec::with_capacity(self.size);
            let mut total = 0usize;
            for &c in &counts {
                displs.push(count_or_abort(&self.world, total));
                total += c as usize;
            }
            count_or_abort(&self.world, total);
            let mut all = vec![0u8; total];
            {
                let mut part = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
                p.gather_varcount_into_root(&send[..], &mut part);
            }
            let mut out = Vec::with_capacity(self.size);
            for (k, &c) in counts.iter().enumerate() {
                let s = displs[k] as usize;
                out.push(all[s + 1..s + c as usize].to_vec());
            }
            Ok(Some(out))
        }
        fn abort(&self, code: i32) -> ! {
            self.world.abort(code)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_a_launcher_the_job_is_serial() {
        if launched_processes() == 1 && std::env::var_os("OMPI_COMM_WORLD_RANK").is_none() {
            let job = start().expect("serial");
            assert_eq!((job.comm().rank(), job.comm().size()), (0, 1));
        }
    }
}
