//! Runtime CPU dispatch of the vector kernels.
//!
//! # Why
//!
//! A portable x86-64 build may use SSE2 only: two `f64` per vector
//! instruction, and two-operand forms that cost a register copy for most
//! operations. The lock-step kernel (four records' recursions per step) and
//! the block quantizer are written so that the compiler vectorizes them;
//! compiled for AVX2 they take one vector instruction where SSE2 takes two.
//! Users should not have to build with `-C target-cpu=native` for that, so
//! the kernel is compiled twice, portable and with AVX2 enabled, and the
//! simulator picks one at run time ([`CpuPath`]).
//!
//! # Bit identity
//!
//! Both copies are the same Rust code: IEEE 754 additions, multiplications,
//! comparisons and selects, which give the same bits on every instruction
//! set. AVX2 does not include FMA, and Rust never contracts a multiply and
//! an add into one rounding on its own, so no result depends on the path
//! (`crates/magsonde-sim/tests/it/lockstep_kernel.rs` compares the two
//! paths record by record, bit for bit, and `magsonde bench` runs the
//! engine both ways).
//!
//! The AVX2 copy also draws the noise of its four records together
//! (`normal_lanes.rs`): the four xoshiro256++ streams in the lanes of
//! AVX2 registers, written with `core::arch` intrinsics (the compiler does
//! not vectorize the generator on its own), each lane's deviates those of
//! `rand_distr::StandardNormal` on its stream.
//!
//! # Safety
//!
//! This is the workspace's only `unsafe` code: two calls of
//! `#[target_feature(enable = "avx2")]` functions (the kernel's frame and
//! the lanes' noise step), which are undefined behaviour on a processor
//! without AVX2. The calls are reachable only through an `Avx2` value, and
//! `Avx2::detect` makes one only after `is_x86_feature_detected!("avx2")`
//! returned `true` on this processor.
#![allow(unsafe_code)]

use crate::normal_lanes::ZigTable;
use crate::sim::BLOCK;

/// Which instruction set the simulator's vector kernels may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CpuPath {
    /// AVX2 if this processor has it (checked at run time), else portable.
    #[default]
    Auto,
    /// The target's baseline only (SSE2 on x86-64). The output is the same
    /// bits; this exists to measure what AVX2 gains and to test that the
    /// paths agree.
    Portable,
}

impl CpuPath {
    /// The instruction set the kernels take on this processor with this
    /// choice: `"avx2"` or `"portable"`.
    pub fn resolved_name(self) -> &'static str {
        if Avx2::detect(self).is_some() {
            "avx2"
        } else {
            "portable"
        }
    }
}

/// Proof that the running processor supports AVX2; only [`Avx2::detect`]
/// makes one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) struct Avx2(());

impl Avx2 {
    /// `Some` if `path` allows AVX2 and the processor has it.
    pub(crate) fn detect(path: CpuPath) -> Option<Avx2> {
        match path {
            CpuPath::Portable => None,
            CpuPath::Auto => {
                #[cfg(target_arch = "x86_64")]
                {
                    if std::is_x86_feature_detected!("avx2") {
                        return Some(Avx2(()));
                    }
                }
                None
            }
        }
    }

    /// Runs `f` inside a function compiled with AVX2 enabled. Everything
    /// `f` inlines (the kernels are `#[inline(always)]`) is compiled for
    /// AVX2; calls it does not inline run as compiled.
    #[inline(always)]
    pub(crate) fn run<T>(self, f: impl FnOnce() -> T) -> T {
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2")]
            #[inline(never)]
            fn with_avx2<T>(f: impl FnOnce() -> T) -> T {
                f()
            }
            // SAFETY: `self` exists only if `is_x86_feature_detected!("avx2")`
            // returned true on this processor (`Avx2::detect`), which is the
            // one requirement for calling a `target_feature(enable = "avx2")`
            // function.
            unsafe { with_avx2(f) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            f()
        }
    }

    /// The lock-step kernel's noise step for four lanes,
    /// `out[r][k] = y[k][r] + σ·z` with `z` the next `StandardNormal`
    /// deviate of lane `r`'s stream (state words `w[·][r]`, advanced), in
    /// AVX2 registers ([`crate::normal_lanes`]).
    #[inline(always)]
    pub(crate) fn noisy_lanes(
        self,
        w: &mut [[u64; 4]; 4],
        t: &ZigTable,
        y: &[[f64; 4]],
        sigma: f64,
        out: &mut [[f64; BLOCK]; 4],
    ) {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: as in `run`: `self` proves that this processor has
            // AVX2, the one requirement of the function.
            unsafe { crate::normal_lanes::noisy_lanes_avx2(w, t, y, sigma, out) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            crate::normal_lanes::noisy_lanes_portable(w, t, y, sigma, out)
        }
    }
}
