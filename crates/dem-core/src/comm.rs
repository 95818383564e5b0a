//! The processes of one job (MPI ranks): a small communicator interface that the rest of the
//! workspace is written against, so that no crate but `dem-mpi` names MPI and the default build
//! needs no MPI installed.
//!
//! [`SerialComm`] is the one-process case, and every caller runs the same code for one and for
//! many processes: a serial job is the one-rank job. `dem-mpi` implements [`Comm`] on MPI.
//!
//! What the interface holds today is what the independent-run fan-out needs (the powder tester's
//! (σc, seed) runs spread over the ranks, the results gathered to rank 0 in job order):
//! broadcast and gather of byte buffers from or to a root rank, and abort. Neighbour exchange
//! and exact all-reduce, for one simulation spread over the ranks, come with the domain
//! decomposition.
//!
//! Every method is collective unless it says otherwise: every rank calls it, in the same order,
//! or the job hangs. Callers therefore carry errors through the collectives as data (a rank's
//! failed run is gathered as its message) instead of returning early on one rank.

/// A group of processes that run one job together (an MPI communicator).
pub trait Comm {
    /// This process's rank, `0..size()`.
    fn rank(&self) -> usize;
    /// The number of processes.
    fn size(&self) -> usize;
    /// Collective: replaces `bytes` on every rank with `root`'s `bytes` (sent with its length, so
    /// the other ranks' buffers may start empty).
    fn broadcast(&self, root: usize, bytes: &mut Vec<u8>) -> anyhow::Result<()>;
    /// Collective: every rank's `bytes` to `root`, which receives them in rank order
    /// (`Some(v)` with `v[r]` from rank `r`); the other ranks receive `None`.
    fn gather(&self, root: usize, bytes: &[u8]) -> anyhow::Result<Option<Vec<Vec<u8>>>>;
    /// Not collective: ends every process of the job with exit code `code` (MPI_Abort). For
    /// faults that only one rank sees and that would otherwise leave the others waiting in a
    /// collective (a panic).
    fn abort(&self, code: i32) -> !;
    /// True on rank 0, the rank that writes a job's shared output.
    fn is_root(&self) -> bool {
        self.rank() == 0
    }
}

/// The communicator of a job on one process: broadcast and gather are copies.
#[derive(Clone, Copy, Debug, Default)]
pub struct SerialComm;

impl Comm for SerialComm {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn broadcast(&self, root: usize, _bytes: &mut Vec<u8>) -> anyhow::Result<()> {
        anyhow::ensure!(root == 0, "broadcast from rank {root} of a one-process job");
        Ok(())
    }
    fn gather(&self, root: usize, bytes: &[u8]) -> anyhow::Result<Option<Vec<Vec<u8>>>> {
        anyhow::ensure!(root == 0, "gather to rank {root} of a one-process job");
        Ok(Some(vec![bytes.to_vec()]))
    }
    fn abort(&self, code: i32) -> ! {
        std::process::exit(code)
    }
}

/// A failure on another rank of the job, carried to this rank as text so that every rank ends
/// with the same error and exit code (a run of a fanned-out sweep failed on rank `rank`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RemoteError {
    /// The rank that failed.
    pub rank: usize,
    /// The error as that rank would print it (with its causes).
    pub message: String,
    /// The exit code that rank's error maps to in the `dem` command (1 run-time failure, 2 bad
    /// input, 3 blow-up).
    pub exit_code: u8,
}

impl std::fmt::Display for RemoteError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} (on rank {})", self.message, self.rank)
    }
}

impl std::error::Error for RemoteError {}

/// The number of processes the job launcher started, read from its environment (Open MPI's
/// `OMPI_COMM_WORLD_SIZE`, or `PMI_SIZE` of MPICH and Slurm); 1 when started without one.
/// Lets a binary built without MPI refuse to run as one of several copies.
pub fn launched_processes() -> usize {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"]
        .iter()
        .filter_map(|k| std::env::var(k).ok())
        .filter_map(|v| v.trim().parse::<usize>().ok())
        .max()
        .unwrap_or(1)
}

/// The number of processes of this job on this machine (Open MPI's
/// `OMPI_COMM_WORLD_LOCAL_SIZE`, `MPI_LOCALNRANKS` of MPICH); 1 when not given.
pub fn local_processes() -> usize {
    ["OMPI_COMM_WORLD_LOCAL_SIZE", "MPI_LOCALNRANKS"]
        .iter()
        .filter_map(|k| std::env::var(k).ok())
        .filter_map(|v| v.trim().parse::<usize>().ok())
        .max()
        .unwrap_or(1)
        .max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serial_comm_is_one_rank_that_copies() {
        let c = SerialComm;
        assert_eq!((c.rank(), c.size(), c.is_root()), (0, 1, true));
        let mut b = vec![1u8, 2, 3];
        c.broadcast(0, &mut b).expect("broadcast");
        assert_eq!(b, [1, 2, 3]);
        assert_eq!(c.gather(0, &[4, 5]).expect("gather"), Some(vec![vec![4, 5]]));
        assert!(c.gather(1, &[]).is_err(), "no rank 1 in a one-process job");
    }
}
