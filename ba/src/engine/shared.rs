//! Disjoint parallel writes into one buffer.
//!
//! The evaluation and Schur passes give every parallel task its own, precomputed, disjoint
//! range of a shared output buffer (a chunk of residuals, one eliminated block, one column of
//! reduced blocks). Splitting the buffer with `split_at_mut` would allocate a list of slices on
//! every iteration; this wrapper hands out the ranges directly instead.

use std::marker::PhantomData;
use std::ops::Range;

/// A `&mut [T]` that parallel tasks may slice into disjoint ranges.
pub(crate) struct SharedMut<'a, T> {
    ptr: *mut T,
    len: usize,
    _borrow: PhantomData<&'a mut [T]>,
}

// SAFETY: the wrapper only hands out slices through `range`, whose contract requires ranges
// used concurrently to be disjoint; `T: Send` makes moving the access across threads sound.
unsafe impl<T: Send> Send for SharedMut<'_, T> {}
unsafe impl<T: Send> Sync for SharedMut<'_, T> {}

impl<'a, T> SharedMut<'a, T> {
    pub(crate) fn new(slice: &'a mut [T]) -> Self {
        Self {
            ptr: slice.as_mut_ptr(),
            len: slice.len(),
            _borrow: PhantomData,
        }
    }

    /// The sub-slice `range`.
    ///
    /// # Safety
    /// Ranges obtained while another is alive (in any thread) must not overlap.
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn range(&self, range: Range<usize>) -> &mut [T] {
        assert!(range.start <= range.end && range.end <= self.len);
        std::slice::from_raw_parts_mut(self.ptr.add(range.start), range.end - range.start)
    }
}
