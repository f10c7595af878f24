//! One process per job: `job.lock` in the job's directory, created exclusively, holds
//! `<host> <pid>` of the process running the job and is removed when it finishes. A second
//! process (another shell, or a Slurm task of an overlapping job list) finds it and leaves the
//! job alone; a lock whose holder is gone (same host, no such process) is taken over with a
//! message. `--collect` treats a job with a live lock as not done (it is being written).

use crate::error::{At, Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// File name of the lock inside a job directory.
pub const LOCK_FILE: &str = "job.lock";

/// A held lock; dropping it removes the file.
#[derive(Debug)]
pub struct JobLock {
    path: PathBuf,
}

impl Drop for JobLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// The outcome of trying to lock a job.
#[derive(Debug)]
pub enum Acquire {
    /// This process holds it now.
    Taken(JobLock),
    /// Another live process holds it (`<host> <pid>`).
    Held(String),
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .ok()
        .filter(|h| !h.is_empty() && !h.contains(' '))
        .unwrap_or_else(|| "localhost".into())
}

/// `<host> <pid>` of this process.
fn me() -> String {
    format!("{} {}", host(), std::process::id())
}

/// Whether the holder written in a lock file may still be running: a process of this host that
/// exists (Linux `/proc`), or any process of another host (which we cannot check).
fn alive(holder: &str) -> bool {
    let mut it = holder.split_whitespace();
    match (it.next(), it.next().and_then(|p| p.parse::<u32>().ok())) {
        (Some(h), Some(pid)) if h == host() => {
            pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists()
        }
        (Some(_), Some(_)) => true,
        // Unreadable or half-written: treat as stale.
        _ => false,
    }
}

/// The holder of `dir`'s lock if a live process holds it.
pub fn holder(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join(LOCK_FILE)).ok()?;
    let h = text.trim().to_string();
    alive(&h).then_some(h)
}

/// Locks the job directory `dir` (which must exist), taking over a stale lock with a message
/// on stderr.
pub fn acquire(dir: &Path) -> Result<Acquire> {
    let path = dir.join(LOCK_FILE);
    for _ in 0..2 {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(mut f) => {
                f.write_all(me().as_bytes()).at(&path)?;
                return Ok(Acquire::Taken(JobLock { path }));
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let h = std::fs::read_to_string(&path).unwrap_or_default();
                let h = h.trim();
                if alive(h) {
                    return Ok(Acquire::Held(h.to_string()));
                }
                eprintln!(
                    "{}: taking over the lock of `{h}`, which is no longer running",
                    path.display()
                );
                std::fs::remove_file(&path).at(&path)?;
            }
            Err(err) => return Err(Error::Io { path, err }),
        }
    }
    Err(Error::Job(format!(
        "{}: could not take the lock",
        path.display()
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_holder_and_stale_locks_are_taken_over() {
        let dir = std::env::temp_dir().join(format!("job-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = acquire(&dir).unwrap();
        assert!(matches!(a, Acquire::Taken(_)));
        // The same host and a live pid (ours): held.
        match acquire(&dir).unwrap() {
            Acquire::Held(h) => assert_eq!(h, me()),
            Acquire::Taken(_) => panic!("locked twice"),
        }
        assert_eq!(holder(&dir), Some(me()));
        drop(a);
        assert!(holder(&dir).is_none() && !dir.join(LOCK_FILE).exists());
        // A lock of a process that is gone (pid beyond the kernel's maximum) is taken over.
        std::fs::write(dir.join(LOCK_FILE), format!("{} 4294967295", host())).unwrap();
        assert!(holder(&dir).is_none());
        assert!(matches!(acquire(&dir).unwrap(), Acquire::Taken(_)));
        // Another host's lock cannot be checked: held.
        std::fs::write(dir.join(LOCK_FILE), "elsewhere 12").unwrap();
        assert!(matches!(acquire(&dir).unwrap(), Acquire::Held(_)));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
