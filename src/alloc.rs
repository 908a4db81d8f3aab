//! [`HugePages`], the `imita` binary's global allocator: the system allocator, with every
//! block of 4 MiB and more aligned to 2 MiB and offered to the kernel for transparent
//! huge pages (`madvise(MADV_HUGEPAGE)`, Linux only; elsewhere the system allocator as is).
//!
//! A dense analysis at state order 2000 works on 32 MB matrices (the state matrix, faer's
//! copy of it, its workspace). On 4 KiB pages such a matrix is 8192 pages: 8192 page
//! faults when it is first written and, while the Hessenberg reduction and the QR sweeps
//! walk its columns, more pages than the TLB holds. On 2 MiB pages it is 16. numpy asks
//! for huge pages the same way for its arrays of 4 MiB and more.
//!
//! Measured on two cores (faer's eigenvalues of a chain's balanced state matrix of order
//! 2000, six interleaved pairs): see the README's section on huge pages.
//!
//! Where the kernel has transparent huge pages off (`never`), or cannot find a free
//! 2 MiB page, the advice is ignored and the memory is ordinary pages: nothing changes
//! but the alignment. A program embedding imita keeps its own allocator; this one is
//! installed by the `imita` binary (`src/main.rs`) and the Python extension
//! (`python/src/lib.rs`).

use std::alloc::{GlobalAlloc, Layout, System};

/// The system allocator, with large blocks on transparent huge pages (see the module).
pub struct HugePages;

/// The size from which a block is aligned and advised: numpy's threshold.
pub const HUGE_FROM: usize = 4 << 20;

/// A huge page on x86-64 and aarch64 (4 KiB base pages).
const HUGE_PAGE: usize = 2 << 20;

/// The layout a block of `layout` is given by the system allocator: aligned to a huge
/// page where it is large (so every 2 MiB of it can be one), else unchanged.
fn system_layout(layout: Layout) -> Layout {
    if cfg!(target_os = "linux") && layout.size() >= HUGE_FROM && layout.align() < HUGE_PAGE {
        // a size of at least 4 MiB rounded to 2 MiB alignment cannot overflow isize
        Layout::from_size_align(layout.size(), HUGE_PAGE).unwrap_or(layout)
    } else {
        layout
    }
}

/// Offers the block `[ptr, ptr + size)` to the kernel for huge pages (before it is
/// touched, so that its first faults take whole huge pages); a refusal is ignored.
#[cfg(target_os = "linux")]
unsafe fn advise(ptr: *mut u8, layout: Layout) {
    if !ptr.is_null() && layout.align() >= HUGE_PAGE && layout.size() >= HUGE_FROM {
        // SAFETY: the block was just allocated with this layout; the advice changes no
        // content, only how the kernel backs the pages.
        unsafe { libc::madvise(ptr.cast(), layout.size(), libc::MADV_HUGEPAGE) };
    }
}

#[cfg(not(target_os = "linux"))]
unsafe fn advise(_ptr: *mut u8, _layout: Layout) {}

// SAFETY: every block is the system allocator's, allocated and freed with the same
// (possibly realigned) layout; `system_layout` is a pure function of the caller's layout,
// so `dealloc` and `realloc` find the layout `alloc` used.
unsafe impl GlobalAlloc for HugePages {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let layout = system_layout(layout);
        // SAFETY: `layout` has a non-zero size, as the caller's has.
        let ptr = unsafe { System.alloc(layout) };
        unsafe { advise(ptr, layout) };
        ptr
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if system_layout(layout) == layout {
            // SAFETY: as in `alloc`
            return unsafe { System.alloc_zeroed(layout) };
        }
        // advised in `alloc` before the zeros are written: those writes are the first faults
        // SAFETY: as in `alloc`; the block holds `layout.size()` bytes
        let ptr = unsafe { self.alloc(layout) };
        if !ptr.is_null() {
            unsafe { std::ptr::write_bytes(ptr, 0, layout.size()) };
        }
        ptr
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `alloc` with `system_layout(layout)`
        unsafe { System.dealloc(ptr, system_layout(layout)) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let old = system_layout(layout);
        let Ok(wanted) = Layout::from_size_align(new_size, layout.align()) else {
            return std::ptr::null_mut();
        };
        let new = system_layout(wanted);
        if old == layout && new == wanted {
            // small before and after: the system's own realloc
            // SAFETY: `ptr` was allocated with `layout`, `new_size` is non-zero
            return unsafe { System.realloc(ptr, layout, new_size) };
        }
        // SAFETY: a fresh block of the new layout, the smaller of the two sizes copied
        // into it, then the old block freed with the layout it was allocated with
        unsafe {
            let fresh = self.alloc(wanted);
            if !fresh.is_null() {
                std::ptr::copy_nonoverlapping(ptr, fresh, layout.size().min(new_size));
                System.dealloc(ptr, old);
            }
            fresh
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fills `n` bytes at `ptr` with a pattern of `seed`.
    unsafe fn fill(ptr: *mut u8, n: usize, seed: u8) {
        for i in 0..n {
            unsafe { *ptr.add(i) = (i as u8).wrapping_mul(31).wrapping_add(seed) };
        }
    }

    unsafe fn holds(ptr: *const u8, n: usize, seed: u8) -> bool {
        (0..n).all(|i| unsafe { *ptr.add(i) } == (i as u8).wrapping_mul(31).wrapping_add(seed))
    }

    #[test]
    fn huge_page_allocator_keeps_contents_alignment_and_zeros_across_the_threshold() {
        let a = HugePages;
        for &(size, align) in &[(64, 8), (HUGE_FROM - 8, 8), (HUGE_FROM, 8), (HUGE_FROM + 12345, 64), (9 << 20, 4096)] {
            let layout = Layout::from_size_align(size, align).unwrap();
            unsafe {
                let p = a.alloc(layout);
                assert!(!p.is_null());
                assert_eq!(p as usize % align, 0, "size {size}: alignment {align} kept");
                if cfg!(target_os = "linux") && size >= HUGE_FROM {
                    assert_eq!(p as usize % HUGE_PAGE, 0, "size {size}: a large block starts on a huge page");
                }
                fill(p, size, 7);
                assert!(holds(p, size, 7));
                a.dealloc(p, layout);

                let z = a.alloc_zeroed(layout);
                assert!((0..size).all(|i| *z.add(i) == 0), "size {size}: zeroed");
                a.dealloc(z, layout);
            }
        }
        // growing and shrinking across the threshold keeps the common prefix
        let sizes = [1000, HUGE_FROM - 1, HUGE_FROM, 3 * HUGE_FROM, HUGE_FROM + 1, 100, 5 * HUGE_FROM];
        unsafe {
            let mut layout = Layout::from_size_align(sizes[0], 16).unwrap();
            let mut p = a.alloc(layout);
            fill(p, layout.size(), 3);
            for &size in &sizes[1..] {
                let keep = layout.size().min(size);
                p = a.realloc(p, layout, size);
                assert!(!p.is_null());
                assert!(holds(p, keep, 3), "{} -> {size} bytes: prefix kept", layout.size());
                layout = Layout::from_size_align(size, 16).unwrap();
                fill(p, size, 3);
            }
            a.dealloc(p, layout);
        }
    }
}
