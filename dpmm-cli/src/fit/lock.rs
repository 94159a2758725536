//! One `dpmm fit` per run directory: `DIR/lock`, created exclusively and
//! holding the owner's process id, removed when the run ends.
//!
//! A lock left by a process that no longer runs (killed with `kill -9`) is
//! taken over on Linux, where `/proc/<pid>` tells whether the owner lives;
//! elsewhere the error says which file to delete.

use crate::error::{CliError, CliResult};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Name of the lock file in a run directory.
pub const FILE: &str = "lock";

/// A held lock; dropping it removes the file.
#[derive(Debug)]
pub struct Lock {
    path: PathBuf,
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Whether process `pid` is known to be gone.
fn is_gone(pid: u32) -> bool {
    if pid == std::process::id() {
        return false; // another run in this process
    }
    cfg!(target_os = "linux") && !Path::new(&format!("/proc/{pid}")).exists()
}

/// Take the lock of run directory `dir` (which must exist).
pub fn acquire(dir: &Path) -> CliResult<Lock> {
    let path = dir.join(FILE);
    for _ in 0..2 {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(mut f) => {
                writeln!(f, "{}", std::process::id()).map_err(|e| CliError::io(&path, e))?;
                return Ok(Lock { path });
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let owner = std::fs::read_to_string(&path)
                    .ok()
                    .and_then(|s| s.trim().parse::<u32>().ok());
                match owner {
                    Some(pid) if is_gone(pid) => {
                        // A stale lock of a killed run: take it over.
                        let _ = std::fs::remove_file(&path);
                    }
                    _ => {
                        let who =
                            owner.map_or("another process".to_string(), |p| format!("process {p}"));
                        return Err(CliError::Usage(format!(
                            "{} is in use by {who} (lock file {}); wait for it to finish, or delete the lock file if no dpmm runs there",
                            dir.display(),
                            path.display()
                        )));
                    }
                }
            }
            Err(e) => return Err(CliError::io(&path, e)),
        }
    }
    Err(CliError::Usage(format!(
        "could not take the lock {}",
        path.display()
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_one_directory_fails_until_the_first_is_dropped() {
        let d = tempfile::tempdir().unwrap();
        let a = acquire(d.path()).unwrap();
        let e = acquire(d.path()).unwrap_err().to_string();
        assert!(e.contains("in use by process") && e.contains("lock"), "{e}");
        drop(a);
        assert!(!d.path().join(FILE).exists());
        let _b = acquire(d.path()).unwrap();
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn a_lock_of_a_dead_process_is_taken_over() {
        let d = tempfile::tempdir().unwrap();
        // pid_max is at most 2^22 on Linux: this pid cannot run.
        std::fs::write(d.path().join(FILE), "4294967\n").unwrap();
        let l = acquire(d.path()).unwrap();
        let owner = std::fs::read_to_string(d.path().join(FILE)).unwrap();
        assert_eq!(owner.trim(), std::process::id().to_string());
        drop(l);
    }
}
