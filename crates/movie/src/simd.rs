//! Whether openh264 was built with its assembly. `openh264-sys2` compiles it only when `nasm`
//! is on the PATH at build time, and falls back to C without a word; cargo does not rebuild
//! it when nasm appears later. The C build encodes a pc greeting about 2× slower
//! (BENCHMARKS.md, session 31), which alone can break the 0.5 s budget, so the service says so.

// openh264's own CPU probe (codec/common/src/cpu.cpp, `extern "C"`): the SIMD features its
// assembly may use, and 0 in a build without assembly (its fallback is `return 0`).
extern "C" {
    fn WelsCPUFeatureDetect(logical_processors: *mut i32) -> u32;
}

/// openh264's SIMD feature flags as it sees this CPU; 0 when it was built without assembly.
pub fn h264_simd_flags() -> u32 {
    let mut cpus = 0i32;
    // SAFETY: the function only reads CPUID and writes one i32 through the pointer, which
    // points at a live local; it keeps no reference and has no other preconditions.
    #[allow(unsafe_code)]
    unsafe {
        WelsCPUFeatureDetect(&mut cpus)
    }
}

/// Whether H.264 encoding runs openh264's assembly (on x86-64 and ARM builds with it).
pub fn h264_uses_simd() -> bool {
    h264_simd_flags() != 0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CI builds with nasm installed (`.ci/run`); a build that silently lost the assembly
    /// would measure a slower encoder than the one BENCHMARKS.md records.
    #[test]
    fn the_encoder_runs_its_assembly_where_ci_requires_it() {
        if std::env::var_os("FACEGREET_REQUIRE_H264_SIMD").is_some() {
            assert!(
                h264_uses_simd(),
                "openh264 was built without its assembly: install nasm, then \
                 `cargo clean -p openh264-sys2` and rebuild"
            );
        }
    }
}
