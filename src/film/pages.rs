//! Memory advice for large films. A fresh film of a few hundred thousand pixels is
//! thousands of 4 KiB pages, each faulted in and zeroed on first touch, a sizeable part
//! of a pass of one sample a pixel; backed by 2 MiB pages where the kernel allows it
//! (transparent huge pages in `madvise` mode, the common default), the same film takes
//! a fraction of that (`benches/REPORT-2026-12-25-common-path.md`).

/// Asks the kernel to back the whole 2 MiB-aligned stretches of `v`'s allocation with
/// huge pages when they are first touched. Only advice: contents and validity do not
/// change, and where it is refused (or off Linux) nothing happens.
pub fn advise_huge<T>(v: &Vec<T>) {
    let bytes = v.capacity() * std::mem::size_of::<T>();
    if let Some((addr, len)) = huge_stretch(v.as_ptr() as usize, bytes) {
        advise(addr, len);
    }
}

const HUGE: usize = 2 << 20;

/// The whole 2 MiB-aligned stretch inside `[start, start + bytes)`: (address, length).
fn huge_stretch(start: usize, bytes: usize) -> Option<(usize, usize)> {
    let first = start.checked_next_multiple_of(HUGE)?;
    let end = start.checked_add(bytes)? / HUGE * HUGE;
    (end > first).then(|| (first, end - first))
}

#[cfg(target_os = "linux")]
fn advise(addr: usize, len: usize) {
    // SAFETY: [addr, addr + len) lies inside one live allocation that the caller owns
    // (a Vec's capacity), page-aligned; MADV_HUGEPAGE neither reads nor writes it, nor
    // changes what it holds, and an error (e.g. huge pages off) is harmless advice lost.
    unsafe {
        libc::madvise(addr as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
    }
}

#[cfg(not(target_os = "linux"))]
fn advise(_addr: usize, _len: usize) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_advised_stretch_is_whole_huge_pages_inside_the_allocation() {
        for start in [0, 4096, HUGE - 16, HUGE, HUGE + 16, 7 * HUGE + 12345] {
            for bytes in [0, 4096, HUGE - 1, HUGE, 2 * HUGE + 1, 21 << 20] {
                match huge_stretch(start, bytes) {
                    Some((a, len)) => {
                        assert!(a >= start && a + len <= start + bytes, "{start} {bytes}");
                        assert_eq!((a % HUGE, len % HUGE), (0, 0));
                        assert!(len > 0);
                        // Nothing whole is left out at either end.
                        assert!(a - start < HUGE && start + bytes - (a + len) < HUGE);
                    }
                    None => assert!(bytes < 2 * HUGE, "{start} {bytes}"),
                }
            }
        }
        assert_eq!(huge_stretch(HUGE, HUGE), Some((HUGE, HUGE)));
        assert_eq!(huge_stretch(usize::MAX - 8, 4), None);
    }
}
