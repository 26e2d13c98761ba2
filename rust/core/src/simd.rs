//! Run-time choice of the instruction set a SIMD kernel is compiled for.
//!
//! The crate builds for a baseline CPU (x86-64: SSE2; a wheel runs
//! anywhere), and the hot kernels are compiled once more with AVX2 by the
//! crate `multiversion`, which detects the CPU once and calls the best copy.
//! A kernel is a [`Kernel`] whose `run` is `#[inline(always)]`: it and the
//! lane arithmetic it inlines (crate `wide`, [`crate::lanes`]) are then
//! compiled inside each copy, so the AVX2 copy runs 256-bit code although
//! `wide` itself was configured for the baseline. FMA is never enabled, so
//! every copy rounds the same way: the level changes speed, never bits.
//!
//! `STOCHPORE_SIMD=baseline` (read once) or [`force_baseline`] makes
//! [`dispatch`] run the baseline copy, to compare the copies on one machine.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU8, Ordering};

/// A SIMD kernel: the work of one call, with its arguments in `self`.
pub trait Kernel {
    type Output;
    /// The kernel's body; implement it `#[inline(always)]` so that it is
    /// compiled for the instruction set of the copy that calls it.
    fn run(self) -> Self::Output;
}

/// The instruction set the dispatched kernels run with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// The build's own target (x86-64: SSE2 unless RUSTFLAGS raise it).
    Baseline,
    /// x86-64 with AVX and AVX2 (no FMA).
    Avx2,
}

impl Level {
    pub fn name(self) -> &'static str {
        match self {
            Level::Baseline => "baseline",
            Level::Avx2 => "avx2",
        }
    }
}

const UNSET: u8 = 0;
const AUTO: u8 = 1;
const BASELINE: u8 = 2;

/// The override: unset (read `STOCHPORE_SIMD` on first use), auto or baseline.
static CHOICE: AtomicU8 = AtomicU8::new(UNSET);

fn choice() -> u8 {
    match CHOICE.load(Ordering::Relaxed) {
        UNSET => {
            static ENV: OnceLock<u8> = OnceLock::new();
            *ENV.get_or_init(|| match std::env::var("STOCHPORE_SIMD").as_deref() {
                Ok("baseline") => BASELINE,
                _ => AUTO,
            })
        }
        c => c,
    }
}

/// Run the baseline copy from now on (`false`: the best the CPU offers).
/// Process-wide; results are the same either way, only the speed differs.
pub fn force_baseline(on: bool) {
    CHOICE.store(if on { BASELINE } else { AUTO }, Ordering::Relaxed);
}

/// The level [`dispatch`] runs kernels with on this machine now.
pub fn level() -> Level {
    if choice() == BASELINE {
        Level::Baseline
    } else if avx2() {
        Level::Avx2
    } else {
        Level::Baseline
    }
}

#[cfg(target_arch = "x86_64")]
fn avx2() -> bool {
    std::is_x86_feature_detected!("avx2")
}

#[cfg(not(target_arch = "x86_64"))]
fn avx2() -> bool {
    false
}

/// Run `k` compiled for the best instruction set of this CPU (or the
/// baseline when forced).
#[inline]
pub fn dispatch<K: Kernel>(k: K) -> K::Output {
    if choice() == BASELINE {
        k.run()
    } else {
        best(k)
    }
}

#[multiversion::multiversion(targets("x86_64+avx+avx2"))]
fn best<K: Kernel>(k: K) -> K::Output {
    k.run()
}
