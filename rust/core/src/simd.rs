//! Run-time choice of the instruction set a SIMD kernel is compiled for.
//!
//! The crate builds for a baseline CPU (x86-64: SSE2; a wheel runs
//! anywhere). A hot kernel is a [`Kernel`]; [`dispatch`] runs it through
//! `multiversion`, which compiles it again for AVX2, detects the CPU once
//! and calls the best copy, with 8 lanes per [`crate::lanes::Pack`] on AVX2
//! (4 in the baseline copy). [`dispatch_wide`] adds an AVX-512 copy (one
//! 512-bit vector per `Pack<8>`) and is kept for the isothermal pore's
//! kernel: an AVX-512 copy of every kernel cost 220 s of the release
//! build's 630 s on the 2-core machine, and on an AVX-512 EPYC the
//! isothermal kernel's ran iso-bench 10-13 % faster while the flow rule's
//! was no faster. Other kernels run their AVX2 copy there. A native build
//! (`target-cpu=native`, see `.cargo/config.toml`) compiles every copy for
//! the CPU it runs on. `Kernel::run` and everything hot it calls must be
//! `#[inline(always)]` (or small `#[inline]`) so that it is compiled inside
//! each copy: a function left out of line runs the baseline code. `wide`'s
//! types keep the width the build was configured with whatever the copy
//! (two SSE2 halves per f64x4 in a baseline build), which is why the
//! dispatched kernels use `Pack`. No kernel asks for a fused multiply-add
//! (`Pack::mul_add` rounds twice) and Rust never fuses on its own, so the
//! AVX-512 copy, whose instruction set has FMA, rounds as every other copy
//! does: the level changes speed, never bits.
//!
//! To put another kernel on it: a struct holding the call's arguments,
//! `impl Kernel` with `#[inline(always)] fn run<const W: usize>(self)`
//! (the body written over `Pack<W>`), `simd::copies!(fn dispatch)` in its
//! module (see there why) and `dispatch(that)`.
//!
//! `STOCHPORE_SIMD=baseline` (read once) or [`force_baseline`] makes
//! [`dispatch`] run the baseline copy (4 lanes), to compare the copies and
//! the widths on one machine;
//! `STOCHPORE_SIMD=avx2` or [`force_avx2`] keeps an AVX-512 CPU on the AVX2
//! copies.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU8, Ordering};

/// A SIMD kernel: the work of one call, with its arguments in `self`.
pub trait Kernel {
    type Output;
    /// The kernel's body with `W` paths per vector (the dispatcher picks W
    /// from the instruction set). Implement it `#[inline(always)]` so that it
    /// is compiled for the instruction set of the copy that calls it.
    fn run<const W: usize>(self) -> Self::Output;
}

/// The instruction set the dispatched kernels run with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// The build's own target (x86-64: SSE2 unless RUSTFLAGS raise it).
    Baseline,
    /// x86-64 with AVX and AVX2 (no FMA): 8 lanes of f64, two 256-bit
    /// vectors per `Pack`, so that every long chain of dependent operations
    /// (the cube root's iterations, the log's division) runs twice side by
    /// side: measured about 6 % faster than 4 lanes on iso-bench and
    /// hmx-hotspot, the same bits.
    Avx2,
    /// x86-64 with AVX-512 F, DQ, VL and BW: 8 lanes of f64 in one 512-bit
    /// vector, for the kernels of [`dispatch_wide`].
    Avx512,
}

impl Level {
    pub fn name(self) -> &'static str {
        match self {
            Level::Baseline => "baseline",
            Level::Avx2 => "avx2",
            Level::Avx512 => "avx512",
        }
    }
}

/// The override: unset (read `STOCHPORE_SIMD` on first use), auto, auto up
/// to AVX2, or the baseline copy. The baseline runs 4 lanes only: an 8-lane
/// baseline copy of every kernel (SSE2 code twice the size) took 218 s of
/// the core's 494 s release build (256 codegen units, 2 cores), and the
/// 8-lane AVX2 copy against the 4-lane baseline already tests that neither
/// the width nor the instruction set changes a bit.
const UNSET: u8 = 0;
pub(crate) const AUTO: u8 = 1;
const AVX2_CAP: u8 = 2;
pub(crate) const BASELINE: u8 = 4;
static CHOICE: AtomicU8 = AtomicU8::new(UNSET);

pub(crate) fn choice() -> u8 {
    // The core's unit-test harness has only the baseline copy (see `best`):
    // its tests check models and schemes; the integration tests the dispatch.
    if cfg!(test) {
        return BASELINE;
    }
    match CHOICE.load(Ordering::Relaxed) {
        UNSET => {
            static ENV: OnceLock<u8> = OnceLock::new();
            *ENV.get_or_init(|| match std::env::var("STOCHPORE_SIMD").as_deref() {
                Ok("baseline") => BASELINE,
                Ok("avx2") => AVX2_CAP,
                _ => AUTO,
            })
        }
        c => c,
    }
}

/// Run the baseline copy (4 lanes) from now on (true), or the best copy the
/// CPU offers (false). Process-wide; tables are the same either way, only
/// the speed differs.
pub fn force_baseline(on: bool) {
    CHOICE.store(if on { BASELINE } else { AUTO }, Ordering::Relaxed);
}

/// Run the AVX2 copies even where the CPU has AVX-512 (the narrower
/// vectors, to compare them or test both); [`force_baseline`]`(false)` lifts
/// it.
pub fn force_avx2() {
    CHOICE.store(AVX2_CAP, Ordering::Relaxed);
}

/// The level [`dispatch_wide`] runs kernels with on this machine now
/// ([`dispatch`] runs AVX2 where this is AVX-512).
pub fn level() -> Level {
    let c = choice();
    if c == BASELINE {
        Level::Baseline
    } else if c == AUTO && avx512() {
        Level::Avx512
    } else if avx2() {
        Level::Avx2
    } else {
        Level::Baseline
    }
}

/// Paths per vector at [`level`].
pub fn width() -> usize {
    match level() {
        Level::Avx2 | Level::Avx512 => 8,
        Level::Baseline => 4,
    }
}

#[cfg(target_arch = "x86_64")]
fn avx2() -> bool {
    std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("avx")
}

#[cfg(not(target_arch = "x86_64"))]
fn avx2() -> bool {
    false
}

/// The AVX-512 subsets of x86-64-v4, which the wide copy is compiled for.
#[cfg(target_arch = "x86_64")]
fn avx512() -> bool {
    std::is_x86_feature_detected!("avx512f")
        && std::is_x86_feature_detected!("avx512dq")
        && std::is_x86_feature_detected!("avx512vl")
        && std::is_x86_feature_detected!("avx512bw")
        && std::is_x86_feature_detected!("fma")
        && avx2()
}

#[cfg(not(target_arch = "x86_64"))]
fn avx512() -> bool {
    false
}

/// `copies!(VIS fn dispatch)` defines, in the module that invokes it,
/// `dispatch` and the copies it runs; `copies!(VIS fn dispatch_wide)` both
/// `dispatch` and `dispatch_wide`. rustc places every instance of
/// a generic function in the codegen unit of the module defining it, so
/// copies defined once here put every kernel of the crate into one unit,
/// whose optimisation then ran alone on one core for minutes of the release
/// build; defined beside each kernel, they spread over the units (and the
/// cores).
macro_rules! copies {
    ($vis:vis fn dispatch) => {
        /// Run `k` compiled for the best instruction set of this CPU (or the
        /// baseline when forced).
        #[inline]
        $vis fn dispatch<K: $crate::simd::Kernel>(k: K) -> K::Output {
            #[cfg(not(test))]
            if $crate::simd::choice() != $crate::simd::BASELINE {
                return best(k);
            }
            baseline(k)
        }

        /// The baseline copy, 4 lanes: out of line, so that a forced
        /// baseline and `best` on a CPU without AVX2 share one copy.
        #[inline(never)]
        fn baseline<K: $crate::simd::Kernel>(k: K) -> K::Output {
            k.run::<4>()
        }

        // The core's own unit-test harness compiles no copy (see `choice`).
        #[cfg(not(test))]
        #[multiversion::multiversion(targets("x86_64+avx2+avx"))]
        fn best<K: $crate::simd::Kernel>(k: K) -> K::Output {
            const AVX2: bool =
                multiversion::target::selected_target!().supports_feature_str("avx2");
            if AVX2 {
                k.run::<8>()
            } else {
                baseline(k)
            }
        }
    };
    ($vis:vis fn dispatch_wide) => {
        $crate::simd::copies!($vis fn dispatch);

        /// `dispatch` with an AVX-512 copy besides. Only the unforced choice
        /// takes it; every override is `dispatch`'s.
        #[inline]
        $vis fn dispatch_wide<K: $crate::simd::Kernel>(k: K) -> K::Output {
            #[cfg(not(test))]
            if $crate::simd::choice() == $crate::simd::AUTO {
                return wide(k);
            }
            dispatch(k)
        }

        /// The AVX-512 copy, or on a CPU without it `best`'s.
        #[cfg(not(test))]
        #[multiversion::multiversion(targets(
            "x86_64+avx512f+avx512dq+avx512vl+avx512bw+avx2+avx+fma"
        ))]
        fn wide<K: $crate::simd::Kernel>(k: K) -> K::Output {
            const AVX512: bool =
                multiversion::target::selected_target!().supports_feature_str("avx512f");
            if AVX512 { k.run::<8>() } else { best(k) }
        }
    };
}
pub(crate) use copies;

// The crate-wide entry points, for kernels outside the core (the CLI's
// generator-only bench row): their instances are compiled in that crate.
copies!(pub fn dispatch_wide);
