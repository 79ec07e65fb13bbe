//! Where the shared test clips are; CI sets FACEGREET_REQUIRE_TESTDATA so their absence fails.

use std::path::PathBuf;

#[allow(unreachable_pub)]
pub fn clip(name: &str) -> Option<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../..");
    let dirs = [
        std::env::var_os("FACEGREET_TESTDATA").map(PathBuf::from),
        Some(root.join("shared/testdata")),
    ];
    for d in dirs.into_iter().flatten() {
        let p = d.join("video").join(name);
        if p.exists() {
            return Some(p);
        }
    }
    assert!(
        std::env::var_os("FACEGREET_REQUIRE_TESTDATA").is_none(),
        "../shared/testdata/video/{name} is required (FACEGREET_REQUIRE_TESTDATA is set)"
    );
    eprintln!("SKIPPED: ../shared/testdata/video/{name} is not beside the checkout");
    None
}
