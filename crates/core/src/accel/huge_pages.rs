//! Transparent huge pages for the scene's large tables.
//!
//! Rays read a large scene's BVH nodes, triangle packs and shading
//! records in an order no cache can follow. On this project's VM a chain
//! of dependent loads over 8 MB took 60 ns a load with 4 KiB pages and
//! 20 ns with 2 MiB pages (its second-level TLB's 2048 entries map 8 MB
//! of small pages; docs/performance.md "Memory"). Linux backs
//! memory with huge pages only where a program asks when the system's
//! setting is `madvise`, the default of several distributions; Embree
//! asks too. Advice only: where the kernel declines, or off Linux,
//! nothing changes but speed. The collapse copies the tables once at
//! load: 0.1–0.2 s of the 1.04 M-triangle scene's 1.1 s BVH build
//! (`make_big_scene DIR 710`, `photonmap info`).

/// The huge page size on x86-64 and most of aarch64's kernels.
#[cfg(any(target_os = "linux", test))]
const HUGE: usize = 2 << 20;

/// Asks for `table`'s whole 2 MiB pages to be huge pages, now
/// (`MADV_COLLAPSE`, Linux 6.1 and later, on memory already written) and
/// when the kernel next scans or faults them (`MADV_HUGEPAGE`). A table
/// under 2 MiB, or the parts of one outside whole aligned huge pages,
/// is left as it is.
pub(crate) fn advise<T>(table: &[T]) {
    #[cfg(target_os = "linux")]
    if let Some((lo, hi)) = whole_huge_pages(table.as_ptr() as usize, std::mem::size_of_val(table)) {
        let (addr, len) = (lo as *mut libc::c_void, hi - lo);
        // SAFETY: `addr..addr + len` lies inside `table`'s allocation, and
        // both advices change only how those pages are backed, never what
        // they hold (`MADV_COLLAPSE` copies them into huge pages).
        // Failures (an older kernel, no huge page free) are ignored.
        #[allow(unsafe_code)]
        unsafe {
            libc::madvise(addr, len, libc::MADV_HUGEPAGE);
            #[cfg(target_env = "gnu")]
            libc::madvise(addr, len, libc::MADV_COLLAPSE);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = table;
}

/// The aligned huge pages that lie wholly inside `start..start + len`,
/// as an address range; `None` when there is none.
#[cfg(any(target_os = "linux", test))]
fn whole_huge_pages(start: usize, len: usize) -> Option<(usize, usize)> {
    let lo = start.checked_next_multiple_of(HUGE)?;
    let hi = (start + len) / HUGE * HUGE;
    (lo < hi).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Only whole aligned huge pages inside the table are advised: the
    /// pages it shares with its neighbours in the heap are left alone.
    #[test]
    fn only_whole_huge_pages_inside_a_table_are_advised() {
        let m = 1 << 20;
        assert_eq!(whole_huge_pages(3 * m, 6 * m), Some((4 * m, 8 * m)));
        assert_eq!(whole_huge_pages(4 * m, 4 * m), Some((4 * m, 8 * m)));
        assert_eq!(whole_huge_pages(4 * m, 4 * m - 1), Some((4 * m, 6 * m)));
        assert_eq!(whole_huge_pages(4 * m, 2 * m - 1), None);
        assert_eq!(whole_huge_pages(3 * m, 2 * m), None, "one page's worth, unaligned");
        assert_eq!(whole_huge_pages(3 * m, 3 * m), Some((4 * m, 6 * m)));
        assert_eq!(whole_huge_pages(0x1234, 100), None);
        assert_eq!(whole_huge_pages(usize::MAX - 10, 5), None, "no overflow at the top");
    }
}
