//! Memory that comes back: a reload reads a new table (the file, 10.5 MB
//! for the default one, and its decoded data, as much again) and then frees
//! the old one. glibc's malloc serves allocations above its mmap threshold
//! with mmap and returns them to the system when freed, but it raises that
//! threshold to the size of any such block freed (up to 32 MB), so that from
//! the first reload on tables come from the heap, which does not shrink:
//! measured, the daemon's RSS stepped from 25 MB to 56 MB at the first
//! reloads and stayed there. Fixing the threshold (one `mallopt` call; no
//! crate wraps it) keeps every block of 256 kB or more an mmap of its own,
//! returned when freed, so RSS after a reload is what it was before.

/// Blocks at least this large are mapped on their own (bytes).
pub const MMAP_THRESHOLD_BYTES: i32 = 256 * 1024;

/// Fix malloc's mmap threshold (glibc only; elsewhere nothing to do).
pub fn fix_mmap_threshold() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets an allocator parameter; it is called before
    // the daemon's threads start allocating from other arenas.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES);
    }
}
