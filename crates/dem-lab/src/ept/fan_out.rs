//! The sweep's runs spread over the processes of a job (`mpirun -np N dem ept …`): each (σc,
//! seed) run is independent, so rank 0 decides which runs are left, rank `r` runs the left
//! runs `r, r + N, r + 2N, …` (in sweep order) with its own threads, and every outcome travels
//! to rank 0 and from there to every rank, so that every rank summarises the same results in
//! sweep order and ends with the same state, error and exit code. One process is the one-rank
//! case of the same code.
//!
//! Outcomes travel as records: job index (u32), kind (u8: done, stopped, failed), exit code
//! (u8), text length (u64) and text, little-endian. A finished run's text is its stored form
//! ([`super::store::encode`]), exact to the bit, so a flow function does not depend on which
//! rank computed which run.

use super::point::{PointOutcome, RunResult};
use super::store;
use anyhow::Context;

const DONE: u8 = 0;
const STOPPED: u8 = 1;
const FAILED: u8 = 2;

/// One decoded record: job index, kind, exit code and text.
pub(super) struct Record {
    pub job: usize,
    pub kind: Kind,
}

/// What a record says about its job.
pub(super) enum Kind {
    /// The run finished (now or in an earlier sweep); its stored text.
    Done(String),
    /// The run stopped at a signal.
    Stopped(usize),
    /// The run failed: the exit code its error maps to and the message.
    Failed(u8, String),
}

/// The exit code of the `dem` command for an error (3 blow-up or particles lost, 2 bad input,
/// 1 otherwise), for a failure sent to the other ranks: the same classes as the command's own.
pub(super) fn exit_code(e: &anyhow::Error) -> u8 {
    if let Some(r) = e.chain().find_map(|c| c.downcast_ref::<dem_core::comm::RemoteError>()) {
        return r.exit_code;
    }
    if e.chain()
        .any(|c| c.downcast_ref::<dem_core::BlowUp>().is_some() || c.downcast_ref::<dem_core::LostParticles>().is_some())
    {
        3
    } else if e.chain().any(|c| {
        c.downcast_ref::<dem_core::BadInput>().is_some()
            || c.downcast_ref::<dem_core::MemoryLimit>().is_some()
            || c.downcast_ref::<dem_io::ScenarioError>().is_some()
    }) {
        2
    } else {
        1
    }
}

fn put(buf: &mut Vec<u8>, job: usize, kind: u8, code: u8, text: &str) -> anyhow::Result<()> {
    let job = u32::try_from(job).context("ept: more than 2^32 runs")?;
    buf.extend_from_slice(&job.to_le_bytes());
    buf.push(kind);
    buf.push(code);
    buf.extend_from_slice(&(text.len() as u64).to_le_bytes());
    buf.extend_from_slice(text.as_bytes());
    Ok(())
}

/// Appends a finished run's record.
pub(super) fn put_done(buf: &mut Vec<u8>, job: usize, fingerprint: &str, r: &RunResult) -> anyhow::Result<()> {
    put(buf, job, DONE, 0, &store::encode(fingerprint, r)?)
}

/// Appends the record of a run's outcome (finished, stopped or failed).
pub(super) fn put_outcome(buf: &mut Vec<u8>, job: usize, fingerprint: &str, r: &anyhow::Result<PointOutcome>) -> anyhow::Result<()> {
    match r {
        Ok(PointOutcome::Done(r)) => put_done(buf, job, fingerprint, r),
        Ok(PointOutcome::Stopped { signal }) => put(buf, job, STOPPED, 0, &signal.to_string()),
        Err(e) => put(buf, job, FAILED, exit_code(e), &format!("{e:#}")),
    }
}

/// Reads every record of `bytes`; a malformed buffer (a bug, never user input) is an error.
pub(super) fn read(bytes: &[u8]) -> anyhow::Result<Vec<Record>> {
    let mut out = Vec::new();
    let mut at = 0usize;
    let bad = || anyhow::anyhow!("ept: a malformed message between the ranks of the job");
    while at < bytes.len() {
        let head = bytes.get(at..at + 14).ok_or_else(bad)?;
        let job = u32::from_le_bytes(head[0..4].try_into().map_err(|_| bad())?) as usize;
        let (kind, code) = (head[4], head[5]);
        let len = usize::try_from(u64::from_le_bytes(head[6..14].try_into().map_err(|_| bad())?)).map_err(|_| bad())?;
        at += 14;
        let text = bytes.get(at..at.checked_add(len).ok_or_else(bad)?).ok_or_else(bad)?;
        let text = String::from_utf8(text.to_vec()).map_err(|_| bad())?;
        at += len;
        let kind = match kind {
            DONE => Kind::Done(text),
            STOPPED => Kind::Stopped(text.parse().map_err(|_| bad())?),
            FAILED => Kind::Failed(code, text),
            _ => return Err(bad()),
        };
        out.push(Record { job, kind });
    }
    Ok(out)
}

/// The job indices as bytes (u32 little-endian each).
pub(super) fn put_jobs(jobs: &[usize]) -> anyhow::Result<Vec<u8>> {
    let mut b = Vec::with_capacity(4 * jobs.len());
    for &j in jobs {
        b.extend_from_slice(&u32::try_from(j).context("ept: more than 2^32 runs")?.to_le_bytes());
    }
    Ok(b)
}

/// Reads what [`put_jobs`] wrote.
pub(super) fn read_jobs(bytes: &[u8]) -> anyhow::Result<Vec<usize>> {
    let chunks = bytes.chunks_exact(4);
    anyhow::ensure!(
        chunks.remainder().is_empty(),
        "ept: a malformed list of runs between the ranks of the job"
    );
    Ok(chunks.map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as usize).collect())
}

/// The runs rank `rank` of `size` computes: every `size`-th of the runs left, from its rank.
pub(super) fn share(todo: &[usize], rank: usize, size: usize) -> Vec<usize> {
    todo.iter().skip(rank).step_by(size.max(1)).copied().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip() {
        let mut b = Vec::new();
        put(&mut b, 3, STOPPED, 0, "15").expect("put");
        put(&mut b, 7, FAILED, 3, "ept run σc = 2e4 Pa, seed 1: blow-up").expect("put");
        put(&mut b, 0, DONE, 0, "{}").expect("put");
        let r = read(&b).expect("read");
        assert_eq!(r.iter().map(|r| r.job).collect::<Vec<_>>(), [3, 7, 0]);
        assert!(matches!(r[0].kind, Kind::Stopped(15)));
        assert!(matches!(&r[1].kind, Kind::Failed(3, m) if m.ends_with("blow-up")));
        assert!(matches!(&r[2].kind, Kind::Done(t) if t == "{}"));
        assert!(read(&b[..b.len() - 1]).is_err(), "a cut message is refused");
        assert_eq!(read_jobs(&put_jobs(&[0, 5, 9]).expect("jobs")).expect("jobs"), [0, 5, 9]);
    }

    #[test]
    fn every_run_left_goes_to_exactly_one_rank() {
        let todo: Vec<usize> = (0..15).filter(|j| j % 4 != 1).collect();
        for size in 1..=5 {
            let mut all: Vec<usize> = (0..size).flat_map(|r| share(&todo, r, size)).collect();
            all.sort_unstable();
            assert_eq!(all, todo, "{size} ranks");
        }
        assert_eq!(share(&todo, 1, 2), [2, 4, 7, 10, 12], "every other run left, from the second");
    }
}
