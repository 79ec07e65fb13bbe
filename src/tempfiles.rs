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
}
