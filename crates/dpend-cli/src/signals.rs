//! SIGINT and SIGTERM: an interrupted run removes the temporary files of the
//! outputs it was writing and exits 130 (SIGINT) or 143 (SIGTERM), the
//! shell's codes for death by those signals. Only SIGKILL can leave a
//! temporary file (`.dpend-*.tmp`, a random name that no later run reads).
//!
//! Every [`crate::output::Staged`] file registers its temporary path here
//! while it exists. The handler runs on a thread of its own (signal-hook's
//! iterator, not in signal context), takes the registry's lock, removes the
//! files and exits. A commit holds the same lock ([`hold`]), so a signal
//! during a commit waits for it: the outputs are all in place or none.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, OnceLock};

/// The temporary files in progress, by ticket number.
fn registry() -> &'static Mutex<Vec<(u64, PathBuf)>> {
    static R: OnceLock<Mutex<Vec<(u64, PathBuf)>>> = OnceLock::new();
    R.get_or_init(|| Mutex::new(Vec::new()))
}

fn lock() -> MutexGuard<'static, Vec<(u64, PathBuf)>> {
    // A panic while holding it cannot leave the list inconsistent: use it.
    registry().lock().unwrap_or_else(|e| e.into_inner())
}

/// A temporary file's registration; dropping it unregisters the file.
#[derive(Debug)]
pub struct Ticket(u64);

impl Drop for Ticket {
    fn drop(&mut self) {
        lock().retain(|(k, _)| *k != self.0);
    }
}

/// Register `path` for removal on a signal.
pub fn register(path: &Path) -> Ticket {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let k = NEXT.fetch_add(1, Ordering::Relaxed);
    lock().push((k, path.to_path_buf()));
    Ticket(k)
}

/// Hold off the signal handler (for a commit, a few renames).
pub fn hold() -> MutexGuard<'static, Vec<(u64, PathBuf)>> {
    lock()
}

/// Start the handler thread. Without it (if the signals cannot be
/// registered) the default action stays: the process dies, files and all.
pub fn install() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    let spawned = std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                let files = lock();
                for (_, p) in files.iter() {
                    let _ = std::fs::remove_file(p);
                }
                let name = if sig == SIGINT { "SIGINT" } else { "SIGTERM" };
                crate::error::note!("dpend: interrupted ({name}); nothing was written");
                std::process::exit(128 + sig);
            }
        });
    drop(spawned);
}
