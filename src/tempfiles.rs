//! Temp files of this process are named `p<pid>-…`, so that processes sharing a data
//! directory can tell theirs apart and a start-up removes only what dead processes left.

/// Whether a local process runs (Linux: `/proc/<pid>`; elsewhere assume it does, and let the
/// lease expire).
pub fn process_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        std::path::Path::new(&format!("/proc/{pid}")).exists()
    } else {
        true
    }
}

/// Remove temp files that dead processes left in `tmp` (renders and media writes name
/// theirs `p<pid>-…`; the older `….tmp<pid>` spelling is understood too). Files of live
/// processes sharing the data directory are kept.
pub fn clean(tmp: &std::path::Path) -> std::io::Result<usize> {
    let me = std::process::id();
    let mut n = 0;
    let Ok(dir) = std::fs::read_dir(tmp) else {
        return Ok(0);
    };
    for e in dir {
        let e = e?;
        if !e.file_type()?.is_file() {
            continue;
        }
        let name = e.file_name().to_string_lossy().to_string();
        let keep = temp_owner(&name).is_some_and(|pid| pid != me && process_alive(pid));
        if !keep {
            std::fs::remove_file(e.path())?;
            n += 1;
        }
    }
    Ok(n)
}

/// The pid in a temp file's name: `p<pid>-…` (leading dot allowed) or `….tmp<pid>`.
fn temp_owner(name: &str) -> Option<u32> {
    let n = name.trim_start_matches('.');
    if let Some(rest) = n.strip_prefix('p') {
        if let Some((pid, _)) = rest.split_once('-') {
            if let Ok(p) = pid.parse() {
                return Some(p);
            }
        }
    }
    n.rsplit_once(".tmp").and_then(|(_, pid)| pid.parse().ok())
}

/// A temp file name owned by this process.
pub fn temp_name(what: &str) -> String {
    format!("p{}-{what}", std::process::id())
}

/// A temp file of one request or job, unique to it (`p<pid>-<128 random bits>-<what>`,
/// created with `O_EXCL`), and removed when the guard is dropped, however the request ends:
/// an answer, an error, or a client that hung up mid-upload. Once the media store has renamed
/// it into place, the removal finds nothing and does nothing (issue 32: one name per process
/// let overlapping uploads write into each other's files).
#[derive(Debug)]
pub struct TempFile {
    path: std::path::PathBuf,
}

impl TempFile {
    /// A new empty file in `dir` (created if missing), its name ending in `what`.
    pub fn new_in(dir: &std::path::Path, what: &str) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        loop {
            let path = dir.join(temp_name(&format!("{}-{what}", random_hex())));
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(_) => return Ok(Self { path }),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e),
            }
        }
    }

    /// Where it is.
    pub fn path(&self) -> &std::path::Path {
        &self.path
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        // One unlink; NotFound once the store has taken the file.
        let _ = std::fs::remove_file(&self.path);
    }
}

fn random_hex() -> String {
    uuid::Uuid::new_v4().simple().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temp_files_of_dead_processes_are_removed_and_live_ones_kept() {
        let d = tempfile::tempdir().unwrap();
        // pid 1 is alive on Linux; a pid above the kernel's maximum never is.
        let live = "p1-render-7-pc.mp4".to_string();
        let dead = "p4194999-render-8-pc.mp4".to_string();
        let old_style = ".render-9-pc.mp4.tmp4194999".to_string();
        let mine = temp_name("x.part");
        for f in [&live, &dead, &old_style, &mine] {
            std::fs::write(d.path().join(f), b"x").unwrap();
        }
        let n = clean(d.path()).unwrap();
        assert_eq!(n, 3);
        assert!(d.path().join(&live).exists());
        assert_eq!(temp_owner(".x.mp4.tmp42"), Some(42));
        assert_eq!(temp_owner("junk"), None);
    }

    #[test]
    fn each_temp_file_has_its_own_name_and_is_gone_when_dropped() {
        let d = tempfile::tempdir().unwrap();
        let a = TempFile::new_in(d.path(), "character.glb").unwrap();
        let b = TempFile::new_in(d.path(), "character.glb").unwrap();
        assert_ne!(a.path(), b.path());
        assert_eq!(
            temp_owner(&a.path().file_name().unwrap().to_string_lossy()),
            Some(std::process::id())
        );
        let (pa, pb) = (a.path().to_path_buf(), b.path().to_path_buf());
        assert!(pa.exists() && pb.exists());
        drop(a);
        assert!(!pa.exists() && pb.exists());
        std::fs::rename(&pb, d.path().join("kept")).unwrap();
        drop(b);
        assert!(d.path().join("kept").exists());
    }
}
