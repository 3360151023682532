//! Moving one direction's populations of a batch of [`LANES`] nodes between the flat population
//! array and a batch row, through an explicit table row of 16 slots (the odd AA step, for rows
//! that are not runs; runs are plain contiguous moves in [`super::aa_solver`]).
//!
//! AVX-512 has gather and scatter instructions, AVX2 gathers only; the portable path moves lane
//! by lane. The variant
//! is selected with the instruction set (see [`super::aa_solver::Isa`]).

use super::collision::{Real, LANES};
use super::sparse_lattice::SplitRow;

/// How an explicit row is moved; `idx` points at its `LANES` slots.
pub trait LaneIo {
    /// `out[l] = p[idx[l]]`.
    ///
    /// # Safety
    /// `idx` must be readable for `LANES` entries and every `p[idx[l]]` in bounds.
    unsafe fn gather<T: Real>(p: *const T, idx: *const u32, out: &mut [T; LANES]);
    /// `p[idx[l]] = v[l]`; the 16 indices must be distinct.
    ///
    /// # Safety
    /// As [`LaneIo::gather`], for writing.
    unsafe fn scatter<T: Real>(p: *mut T, idx: *const u32, v: &[T; LANES]);
    /// `out[l] = p[idx[l] − base]` where `base ≤ idx[l] < base + len`, else `other[l]`: the
    /// values at the nodes a table row streams to, with `other` for its bounce-back lanes.
    ///
    /// # Safety
    /// `idx` readable for `LANES` entries, `p` for `len` values; `base + len` below 2³¹.
    unsafe fn gather_offset_or<T: Real>(p: *const T, idx: *const u32, base: u32, len: u32, other: &[T; LANES], out: &mut [T; LANES]);
    /// `out[l] = p[row.base[q] + l]` for the lanes of piece q, `own[l]` for the bounce-back
    /// lanes: each piece's whole 16-lane window is loaded and its lanes blended in.
    ///
    /// # Safety
    /// `p.wrapping_add(row.base[q])` is readable for 16 values for each of the three pieces and
    /// `own` for 16, and nothing writes them meanwhile: the lanes not selected are read too.
    unsafe fn load_split<T: Real>(p: *const T, row: &SplitRow, own: *const T, out: &mut [T; LANES]);
    /// The row's 16 slots, the bounce-back lanes' from `own` (the slot of lane 0's node there).
    ///
    /// # Safety
    /// The instruction set of `Self` is enabled (the kernels that inline this enable it).
    #[inline(always)]
    unsafe fn split_slots(row: &SplitRow, own: u32) -> [u32; LANES] {
        row.slots(own)
    }
    /// Whether a split row is cheaper moved in place by [`LaneIo::load_split_exact`] and
    /// [`LaneIo::store_split`] than expanded by [`LaneIo::split_slots`] into a gather and a
    /// scatter (masked vector loads and stores where the instruction set has them).
    const SPLIT_IN_PLACE: bool = false;
    /// As [`LaneIo::load_split`], reading only the row's own slots: the pieces' lanes of `p`
    /// and the bounce-back lanes of `own`, so the rest of each window may be written meanwhile.
    ///
    /// # Safety
    /// Those slots are readable and nothing writes them meanwhile.
    #[inline(always)]
    unsafe fn load_split_exact<T: Real>(p: *const T, row: &SplitRow, own: *const T, out: &mut [T; LANES]) {
        Portable::load_split(p, row, own, out)
    }
    /// `p[row.base[q] + l] = v[l]` for the lanes of piece q, `own[l] = v[l]` for the
    /// bounce-back lanes; nothing else is written.
    ///
    /// # Safety
    /// Those slots are writable and no other thread reads or writes them meanwhile.
    #[inline(always)]
    unsafe fn store_split<T: Real>(p: *mut T, row: &SplitRow, own: *mut T, v: &[T; LANES]) {
        let idx = row.slots(0);
        for l in 0..LANES {
            if row.bounce >> l & 1 != 0 {
                *own.add(l) = v[l];
            } else {
                *p.wrapping_add(idx[l] as usize) = v[l];
            }
        }
    }
}

/// Plain Rust, lane by lane.
pub struct Portable;

impl LaneIo for Portable {
    #[inline(always)]
    unsafe fn gather<T: Real>(p: *const T, idx: *const u32, out: &mut [T; LANES]) {
        for l in 0..LANES {
            out[l] = *p.add(*idx.add(l) as usize);
        }
    }
    #[inline(always)]
    unsafe fn scatter<T: Real>(p: *mut T, idx: *const u32, v: &[T; LANES]) {
        for l in 0..LANES {
            *p.add(*idx.add(l) as usize) = v[l];
        }
    }
    #[inline(always)]
    unsafe fn gather_offset_or<T: Real>(p: *const T, idx: *const u32, base: u32, len: u32, other: &[T; LANES], out: &mut [T; LANES]) {
        for l in 0..LANES {
            let r = (*idx.add(l)).wrapping_sub(base);
            out[l] = if r < len { *p.add(r as usize) } else { other[l] };
        }
    }
    #[inline(always)]
    unsafe fn load_split<T: Real>(p: *const T, row: &SplitRow, own: *const T, out: &mut [T; LANES]) {
        // SAFETY (contract): only the bounce-back lanes of `own` and each piece's own lanes of
        // `p` are read, all readable by the trait's contract.
        let idx = row.slots(0);
        for l in 0..LANES {
            out[l] = if row.bounce >> l & 1 != 0 { *own.add(l) } else { *p.wrapping_add(idx[l] as usize) };
        }
    }
}

/// AVX-512 gathers and scatters with 32-bit signed indices: valid while every slot index is
/// below 2³¹ (the solver falls back to [`Portable`] above that, about 113 M fluid nodes).
#[cfg(target_arch = "x86_64")]
pub struct Avx512;

/// Largest slot count the AVX-512 path addresses.
pub const AVX512_MAX_SLOTS: usize = i32::MAX as usize;

// SAFETY: as for `Avx2` below; the masked loads and stores of `load_split`, `load_split_exact` and
// `store_split` access only their selected lanes (masked-off lanes are neither read, written nor
// able to fault), which are the row's own slots.
#[cfg(target_arch = "x86_64")]
impl LaneIo for Avx512 {
    #[inline(always)]
    unsafe fn gather<T: Real>(p: *const T, idx: *const u32, out: &mut [T; LANES]) {
        use std::arch::x86_64::*;
        let vi = _mm512_loadu_si512(idx as *const __m512i);
        if std::mem::size_of::<T>() == 4 {
            _mm512_storeu_ps(out.as_mut_ptr() as *mut f32, _mm512_i32gather_ps::<4>(vi, p as *const f32));
        } else {
            let o = out.as_mut_ptr() as *mut f64;
            let (lo, hi) = (_mm512_castsi512_si256(vi), _mm512_extracti64x4_epi64::<1>(vi));
            _mm512_storeu_pd(o, _mm512_i32gather_pd::<8>(lo, p as *const f64));
            _mm512_storeu_pd(o.add(8), _mm512_i32gather_pd::<8>(hi, p as *const f64));
        }
    }
    #[inline(always)]
    unsafe fn scatter<T: Real>(p: *mut T, idx: *const u32, v: &[T; LANES]) {
        use std::arch::x86_64::*;
        let vi = _mm512_loadu_si512(idx as *const __m512i);
        if std::mem::size_of::<T>() == 4 {
            _mm512_i32scatter_ps::<4>(p as *mut f32, vi, _mm512_loadu_ps(v.as_ptr() as *const f32));
        } else {
            let s = v.as_ptr() as *const f64;
            let (lo, hi) = (_mm512_castsi512_si256(vi), _mm512_extracti64x4_epi64::<1>(vi));
            _mm512_i32scatter_pd::<8>(p as *mut f64, lo, _mm512_loadu_pd(s));
            _mm512_i32scatter_pd::<8>(p as *mut f64, hi, _mm512_loadu_pd(s.add(8)));
        }
    }
    #[inline(always)]
    unsafe fn gather_offset_or<T: Real>(p: *const T, idx: *const u32, base: u32, len: u32, other: &[T; LANES], out: &mut [T; LANES]) {
        use std::arch::x86_64::*;
        let rel = _mm512_sub_epi32(_mm512_loadu_si512(idx as *const __m512i), _mm512_set1_epi32(base as i32));
        let m = _mm512_cmplt_epu32_mask(rel, _mm512_set1_epi32(len as i32));
        if std::mem::size_of::<T>() == 4 {
            let src = _mm512_loadu_ps(other.as_ptr() as *const f32);
            _mm512_storeu_ps(out.as_mut_ptr() as *mut f32, _mm512_mask_i32gather_ps::<4>(src, m, rel, p as *const f32));
        } else {
            let (o, s) = (out.as_mut_ptr() as *mut f64, other.as_ptr() as *const f64);
            let (lo, hi) = (_mm512_castsi512_si256(rel), _mm512_extracti64x4_epi64::<1>(rel));
            _mm512_storeu_pd(o, _mm512_mask_i32gather_pd::<8>(_mm512_loadu_pd(s), m as u8, lo, p as *const f64));
            _mm512_storeu_pd(o.add(8), _mm512_mask_i32gather_pd::<8>(_mm512_loadu_pd(s.add(8)), (m >> 8) as u8, hi, p as *const f64));
        }
    }
    #[inline(always)]
    unsafe fn load_split<T: Real>(p: *const T, row: &SplitRow, own: *const T, out: &mut [T; LANES]) {
        use std::arch::x86_64::*;
        if std::mem::size_of::<T>() == 4 {
            let mut v = _mm512_loadu_ps(own as *const f32);
            for q in 0..3 {
                v = _mm512_mask_loadu_ps(v, row.lanes[q], p.wrapping_add(row.base[q] as usize) as *const f32);
            }
            _mm512_storeu_ps(out.as_mut_ptr() as *mut f32, v);
        } else {
            for h in 0..2 {
                let mut v = _mm512_loadu_pd((own as *const f64).add(8 * h));
                for q in 0..3 {
                    let src = (p.wrapping_add(row.base[q] as usize) as *const f64).wrapping_add(8 * h);
                    v = _mm512_mask_loadu_pd(v, (row.lanes[q] >> (8 * h)) as u8, src);
                }
                _mm512_storeu_pd((out.as_mut_ptr() as *mut f64).add(8 * h), v);
            }
        }
    }
    #[inline(always)]
    unsafe fn split_slots(row: &SplitRow, own: u32) -> [u32; LANES] {
        use std::arch::x86_64::*;
        let mut idx = [0u32; LANES];
        // SAFETY: register arithmetic and one store into `idx`'s 16 entries; AVX-512F is
        // enabled by the caller's contract.
        unsafe {
            let iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
            let mut v = _mm512_add_epi32(iota, _mm512_set1_epi32(own as i32));
            for q in 0..3 {
                v = _mm512_mask_add_epi32(v, row.lanes[q], iota, _mm512_set1_epi32(row.base[q] as i32));
            }
            _mm512_storeu_si512(idx.as_mut_ptr() as *mut __m512i, v);
        }
        idx
    }
    const SPLIT_IN_PLACE: bool = true;
    #[inline(always)]
    unsafe fn load_split_exact<T: Real>(p: *const T, row: &SplitRow, own: *const T, out: &mut [T; LANES]) {
        use std::arch::x86_64::*;
        // Masked-off lanes are neither read nor able to fault: only the row's own slots are touched.
        if std::mem::size_of::<T>() == 4 {
            let mut v = _mm512_maskz_loadu_ps(row.bounce, own as *const f32);
            for q in 0..3 {
                v = _mm512_mask_loadu_ps(v, row.lanes[q], p.wrapping_add(row.base[q] as usize) as *const f32);
            }
            _mm512_storeu_ps(out.as_mut_ptr() as *mut f32, v);
        } else {
            for h in 0..2 {
                let mut v = _mm512_maskz_loadu_pd((row.bounce >> (8 * h)) as u8, (own as *const f64).wrapping_add(8 * h));
                for q in 0..3 {
                    let src = (p.wrapping_add(row.base[q] as usize) as *const f64).wrapping_add(8 * h);
                    v = _mm512_mask_loadu_pd(v, (row.lanes[q] >> (8 * h)) as u8, src);
                }
                _mm512_storeu_pd((out.as_mut_ptr() as *mut f64).add(8 * h), v);
            }
        }
    }
    #[inline(always)]
    unsafe fn store_split<T: Real>(p: *mut T, row: &SplitRow, own: *mut T, v: &[T; LANES]) {
        use std::arch::x86_64::*;
        if std::mem::size_of::<T>() == 4 {
            let x = _mm512_loadu_ps(v.as_ptr() as *const f32);
            _mm512_mask_storeu_ps(own as *mut f32, row.bounce, x);
            for q in 0..3 {
                _mm512_mask_storeu_ps(p.wrapping_add(row.base[q] as usize) as *mut f32, row.lanes[q], x);
            }
        } else {
            for h in 0..2 {
                let x = _mm512_loadu_pd((v.as_ptr() as *const f64).add(8 * h));
                _mm512_mask_storeu_pd((own as *mut f64).wrapping_add(8 * h), (row.bounce >> (8 * h)) as u8, x);
                for q in 0..3 {
                    let dst = (p.wrapping_add(row.base[q] as usize) as *mut f64).wrapping_add(8 * h);
                    _mm512_mask_storeu_pd(dst, (row.lanes[q] >> (8 * h)) as u8, x);
                }
            }
        }
    }
}

/// AVX2 gathers of f32 (8 lanes per instruction) with 32-bit signed indices, as [`Avx512`].
/// f64 moves lane by lane, as do all stores (AVX2 has no scatter): on a Zen 2 core the 4-lane
/// f64 gathers measured 1–5 % slower than scalar loads, the f32 ones 2–6 % faster (`bench color`).
/// Only for code compiled with AVX2 enabled, on slot counts below 2³¹
/// ([`super::aa_solver::Isa::for_gather_slots`]).
#[cfg(target_arch = "x86_64")]
pub struct Avx2;

// SAFETY: each method reads and writes exactly the lanes the trait's contract makes valid:
// `idx` holds 16 readable u32 (two unaligned 256-bit loads), `out` and `other` are 16-lane arrays,
// and every gathered `p[idx[l]]` is in bounds by the caller's contract; the indices fit a signed
// 32-bit gather because the solver takes this path only below 2³¹ slots. In `gather_offset_or`
// the masked-off lanes (bounce-back) are not read at all. `load_split` reads `own` and each
// piece's whole window, which its contract makes readable and unwritten. The intrinsics need
// AVX2, which the `*_avx2` kernels that inline these enable and select only after detecting it.
#[cfg(target_arch = "x86_64")]
impl LaneIo for Avx2 {
    #[inline(always)]
    unsafe fn gather<T: Real>(p: *const T, idx: *const u32, out: &mut [T; LANES]) {
        use std::arch::x86_64::*;
        if std::mem::size_of::<T>() != 4 {
            return Portable::gather(p, idx, out);
        }
        let (o, q) = (out.as_mut_ptr() as *mut f32, p as *const f32);
        for h in 0..2 {
            let vi = _mm256_loadu_si256(idx.add(8 * h) as *const __m256i);
            _mm256_storeu_ps(o.add(8 * h), _mm256_i32gather_ps::<4>(q, vi));
        }
    }
    #[inline(always)]
    unsafe fn scatter<T: Real>(p: *mut T, idx: *const u32, v: &[T; LANES]) {
        Portable::scatter(p, idx, v)
    }
    #[inline(always)]
    unsafe fn gather_offset_or<T: Real>(p: *const T, idx: *const u32, base: u32, len: u32, other: &[T; LANES], out: &mut [T; LANES]) {
        use std::arch::x86_64::*;
        if std::mem::size_of::<T>() != 4 {
            return Portable::gather_offset_or(p, idx, base, len, other, out);
        }
        // Unsigned `rel < len` as a signed compare of both with the sign bit flipped.
        let (b, sign) = (_mm256_set1_epi32(base as i32), _mm256_set1_epi32(i32::MIN));
        let lim = _mm256_xor_si256(_mm256_set1_epi32(len as i32), sign);
        let (o, s, q) = (out.as_mut_ptr() as *mut f32, other.as_ptr() as *const f32, p as *const f32);
        for h in 0..2 {
            let rel = _mm256_sub_epi32(_mm256_loadu_si256(idx.add(8 * h) as *const __m256i), b);
            let m = _mm256_cmpgt_epi32(lim, _mm256_xor_si256(rel, sign));
            // Masked-off lanes are not read, so the bounce-back lanes' indices need not be valid.
            let v = _mm256_mask_i32gather_ps::<4>(_mm256_loadu_ps(s.add(8 * h)), q, rel, _mm256_castsi256_ps(m));
            _mm256_storeu_ps(o.add(8 * h), v);
        }
    }
    #[inline(always)]
    unsafe fn load_split<T: Real>(p: *const T, row: &SplitRow, own: *const T, out: &mut [T; LANES]) {
        use std::arch::x86_64::*;
        // Whole windows and blends: this Zen 2's masked loads measured slower than its gathers.
        if std::mem::size_of::<T>() == 4 {
            for h in 0..2 {
                let mut v = _mm256_loadu_ps((own as *const f32).add(8 * h));
                for q in 0..3 {
                    let src = (p.wrapping_add(row.base[q] as usize) as *const f32).wrapping_add(8 * h);
                    v = _mm256_blendv_ps(v, _mm256_loadu_ps(src), _mm256_castsi256_ps(lanes8(row.lanes[q], h)));
                }
                _mm256_storeu_ps((out.as_mut_ptr() as *mut f32).add(8 * h), v);
            }
        } else {
            let bits = _mm256_setr_epi64x(1, 2, 4, 8);
            for h in 0..4 {
                let mut v = _mm256_loadu_pd((own as *const f64).add(4 * h));
                for q in 0..3 {
                    let m = _mm256_set1_epi64x(((row.lanes[q] >> (4 * h)) & 0xf) as i64);
                    let m = _mm256_cmpeq_epi64(_mm256_and_si256(m, bits), bits);
                    let src = (p.wrapping_add(row.base[q] as usize) as *const f64).wrapping_add(4 * h);
                    v = _mm256_blendv_pd(v, _mm256_loadu_pd(src), _mm256_castsi256_pd(m));
                }
                _mm256_storeu_pd((out.as_mut_ptr() as *mut f64).add(4 * h), v);
            }
        }
    }
    #[inline(always)]
    unsafe fn split_slots(row: &SplitRow, own: u32) -> [u32; LANES] {
        use std::arch::x86_64::*;
        let mut idx = [0u32; LANES];
        // SAFETY: register arithmetic and two stores into `idx`'s 16 entries; AVX2 is enabled
        // by the caller's contract.
        unsafe {
            for h in 0..2 {
                let iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
                let lane = _mm256_add_epi32(iota, _mm256_set1_epi32(8 * h as i32));
                let mut v = _mm256_add_epi32(lane, _mm256_set1_epi32(own as i32));
                for q in 0..3 {
                    let piece = _mm256_add_epi32(lane, _mm256_set1_epi32(row.base[q] as i32));
                    v = _mm256_blendv_epi8(v, piece, lanes8(row.lanes[q], h));
                }
                _mm256_storeu_si256(idx.as_mut_ptr().add(8 * h) as *mut __m256i, v);
            }
        }
        idx
    }
}

/// All-ones in the 32-bit lanes of half h (lanes 8h..8h + 8) whose bit is set in `m`.
///
/// # Safety
/// Register arithmetic only; the caller runs with AVX2 enabled (the `Avx2` kernels inline it).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn lanes8(m: u16, h: usize) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    let v = _mm256_set1_epi32(((m >> (8 * h)) & 0xff) as i32);
    _mm256_cmpeq_epi32(_mm256_and_si256(v, bits), bits)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both paths move exactly what a lane-by-lane loop moves, in f32 and f64.
    fn check<T: Real, IO: LaneIo>() {
        let data: Vec<T> = (0..4096).map(|v| T::c(v as f64 * 0.5)).collect();
        let rows: Vec<[u32; LANES]> = vec![
            std::array::from_fn(|l| 100 + l as u32),              // a run
            std::array::from_fn(|l| (l as u32 * 37 + 11) % 4000), // scattered
            std::array::from_fn(|l| if l == 7 { 3000 } else { 200 + l as u32 }), // a run broken once
        ];
        for idx in &rows {
            let mut out = [T::zero(); LANES];
            // SAFETY: 16 indices, each below data's 4096 entries.
            unsafe { IO::gather(data.as_ptr(), idx.as_ptr(), &mut out) };
            for l in 0..LANES {
                assert_eq!(out[l], data[idx[l] as usize]);
            }
            let mut dst = vec![T::zero(); 4096];
            let v: [T; LANES] = std::array::from_fn(|l| T::c(l as f64 + 1.0));
            // SAFETY: 16 distinct indices, each below dst's 4096 entries.
            unsafe { IO::scatter(dst.as_mut_ptr(), idx.as_ptr(), &v) };
            for l in 0..LANES {
                assert_eq!(dst[idx[l] as usize], v[l]);
            }
            assert_eq!(dst.iter().filter(|x| **x != T::zero()).count(), LANES);
            // Offset gather: lanes inside [base, base + len) read data[idx − base], the rest `other`.
            let (base, len) = (150u32, 2000u32);
            let other: [T; LANES] = std::array::from_fn(|l| T::c(-1.0 - l as f64));
            // SAFETY: lanes inside [base, base + len) read below 2000 < 4096 entries; base + len < 2³¹.
            unsafe { IO::gather_offset_or(data.as_ptr(), idx.as_ptr(), base, len, &other, &mut out) };
            for l in 0..LANES {
                let r = idx[l].wrapping_sub(base);
                assert_eq!(out[l], if r < len { data[r as usize] } else { other[l] }, "lane {l}");
            }
        }
    }

    /// A split row moved by `IO` as the slots of [`SplitRow::slots`] define it: its expansion,
    /// both loads, and a store that writes the row's 16 slots and nothing else.
    fn check_split<T: Real, IO: LaneIo>() {
        let data: Vec<T> = (0..64).map(|v| T::c(v as f64)).collect();
        let own: Vec<T> = (0..LANES).map(|l| T::c(-1.0 - l as f64)).collect();
        let rows = [
            SplitRow { base: [10, 2, 40], lanes: [0x00f0, 0x0f00, 0x3000], bounce: 0xc00f },
            SplitRow { base: [5, 5, 5], lanes: [0xffff, 0, 0], bounce: 0 },
            SplitRow { base: [30, 30, 30], lanes: [0x00ff, 0, 0], bounce: 0xff00 },
        ];
        for row in &rows {
            let slots = row.slots(1000);
            // SAFETY: the caller enables IO's instruction set.
            assert_eq!(unsafe { IO::split_slots(row, 1000) }, slots);
            let want: [T; LANES] = std::array::from_fn(|l| if row.bounce >> l & 1 != 0 { own[l] } else { data[slots[l] as usize] });
            let (mut a, mut b) = ([T::zero(); LANES], [T::zero(); LANES]);
            // SAFETY: the windows 2.., 5.., 10.., 30.., 40.. end below 56 < 64 values; own holds 16.
            unsafe {
                IO::load_split(data.as_ptr(), row, own.as_ptr(), &mut a);
                IO::load_split_exact(data.as_ptr(), row, own.as_ptr(), &mut b);
            }
            assert_eq!(a, want);
            assert_eq!(b, want);
            let (mut dst, mut own_dst) = (vec![T::zero(); 64], vec![T::zero(); LANES]);
            let v: [T; LANES] = std::array::from_fn(|l| T::c(l as f64 + 1.0));
            // SAFETY: as above, for writing.
            unsafe { IO::store_split(dst.as_mut_ptr(), row, own_dst.as_mut_ptr(), &v) };
            for l in 0..LANES {
                if row.bounce >> l & 1 != 0 {
                    assert_eq!(own_dst[l], v[l], "bounce lane {l}");
                } else {
                    assert_eq!(dst[slots[l] as usize], v[l], "lane {l}");
                }
            }
            let written = dst.iter().chain(&own_dst).filter(|x| **x != T::zero()).count();
            assert_eq!(written, LANES, "only the row's 16 slots are written");
        }
    }

    /// A split row's lanes: pieces (one based below lane 0's slot) and bounce-back lanes.
    #[test]
    fn split_rows_load_their_lanes() {
        let data: Vec<f64> = (0..64).map(|v| v as f64).collect();
        let own: Vec<f64> = (0..LANES).map(|l| -1.0 - l as f64).collect();
        let row = SplitRow { base: [10, 2, 40], lanes: [0x00f0, 0x0f00, 0x3000], bounce: 0xc00f };
        let mut out = [0.0; LANES];
        // SAFETY: the windows 10.., 2.., 40.. end below 56 < 64 values; own holds 16.
        unsafe { Portable::load_split(data.as_ptr(), &row, own.as_ptr(), &mut out) };
        let slots = row.slots(1000);
        for l in 0..LANES {
            let want = if row.bounce >> l & 1 != 0 { own[l] } else { data[slots[l] as usize] };
            assert_eq!(out[l], want, "lane {l}");
            assert_eq!(slots[l] >= 1000, row.bounce >> l & 1 != 0);
        }
    }

    #[test]
    fn portable_moves_lanes() {
        check::<f32, Portable>();
        check::<f64, Portable>();
        check_split::<f32, Portable>();
        check_split::<f64, Portable>();
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_moves_lanes() {
        if !(std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")) {
            eprintln!("no AVX2 here: skipped");
            return;
        }
        #[target_feature(enable = "avx2,fma")]
        unsafe fn run() {
            check::<f32, Avx2>();
            check::<f64, Avx2>();
            check_split::<f32, Avx2>();
            check_split::<f64, Avx2>();
        }
        // SAFETY: AVX2 and FMA were detected above.
        unsafe { run() }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx512_moves_lanes() {
        if !(std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")) {
            eprintln!("no AVX-512 here: skipped");
            return;
        }
        #[target_feature(enable = "avx512f,avx2,fma")]
        unsafe fn run() {
            check::<f32, Avx512>();
            check::<f64, Avx512>();
            check_split::<f32, Avx512>();
            check_split::<f64, Avx512>();
        }
        // SAFETY: AVX-512F, AVX2 and FMA were detected above.
        unsafe { run() }
    }
}
