//! The instruction set a controller runs its kernels with, chosen once when it is built.
//!
//! A default build targets the x86-64 baseline (SSE2), which every x86-64 CPU runs, while most
//! have AVX2 and FMA. So a controller detects them once, at construction, and then runs an
//! instance of the same generated code compiled for them ([`Isa::Avx2Fma`]): VEX three-operand
//! encoding (fewer register moves and spills in the long straight-line kernels), links handed to
//! the kernels by column, which LLVM's SLP vectoriser packs across the links into 256-bit
//! registers ([`Target::WIDE_VECTORS`]), and, for a batch, 4 states per register instead of 2.
//!
//! What that buys, measured on a Sapphire Rapids Xeon (default build, no `RUSTFLAGS`), as the
//! ratio to SymPy's generated C in the side-by-side harness, `LBCS_ISA=baseline` against the
//! detected AVX2 (`FLAVORS=baseline ../shared/perf-anchors/run.sh . 1:1 3:1 8:1 16:1 16:4`):
//! `control` 1.02 → 0.96, 0.96 → 0.93, 1.07 → 0.85, 0.86 → 0.67, 0.76 → 0.69; `control_batch`
//! 0.77 → 0.66, 0.88 → 0.67, 1.06 → 0.79, 0.89 → 0.78, 0.73 → 0.66. The baseline path (the one
//! valgrind runs) pays for the dispatch in instructions: 1–3 % in `control`, up to 10 % in the
//! batch at n ≥ 8.
//!
//! Both instances run the same operations in the same order: Rust never contracts `a·b + c` into
//! a fused multiply-add by itself, so enabling FMA changes no result, and the two give the same
//! bits (a property test holds them to it).
//!
//! Calling a `#[target_feature]` function from code compiled without those features is `unsafe`:
//! the caller must know that the CPU has them. This is the one module of the crate that does it,
//! only through a [`Detected`], which holds [`Isa::Avx2Fma`] only once the CPU said it has both.
//! Without `std` there is no run-time detection: the build's own target features decide.

/// The instruction set a controller evaluates with. A new controller picks the best one this CPU
/// has ([`Isa::detect`]); `with_isa` tells it to use another (for example [`Isa::Baseline`], to
/// compare the two).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Isa {
    /// The compilation target's own features: runs on every CPU the binary runs on.
    Baseline,
    /// x86-64 with AVX2 and FMA: the same code compiled for them, with 4-state batch lanes.
    Avx2Fma,
}

impl Isa {
    /// The best instruction set of this CPU, unless the environment variable `LBCS_ISA` is
    /// `baseline` or the process runs under valgrind (3.19 cannot decode some AVX2 moves, such
    /// as `vmovq xmm, xmm`, and instruction counts under it should stay possible).
    #[cfg(feature = "std")]
    #[must_use]
    pub fn detect() -> Isa {
        let says = |name: &str, part: &str| {
            std::env::var_os(name).is_some_and(|value| value.to_string_lossy().contains(part))
        };
        if says("LBCS_ISA", "baseline") || says("LD_PRELOAD", "vgpreload") {
            Isa::Baseline
        } else {
            Isa::Avx2Fma.available_or_baseline()
        }
    }

    /// Whether this CPU runs `self` (without `std`: whether the build targets it).
    #[must_use]
    pub fn is_available(self) -> bool {
        match self {
            Isa::Baseline => true,
            #[cfg(all(target_arch = "x86_64", feature = "std"))]
            Isa::Avx2Fma => {
                std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
            }
            #[cfg(not(all(target_arch = "x86_64", feature = "std")))]
            Isa::Avx2Fma => cfg!(all(
                target_arch = "x86_64",
                target_feature = "avx2",
                target_feature = "fma"
            )),
        }
    }

    /// `self` if this CPU runs it, else [`Isa::Baseline`].
    #[must_use]
    pub fn available_or_baseline(self) -> Isa {
        if self.is_available() {
            self
        } else {
            Isa::Baseline
        }
    }
}

/// Lanes of a batch on the baseline: one register of `f64` ([`crate::batch::LANES`]).
#[cfg(feature = "std")]
pub(crate) const BASELINE_LANES: usize = crate::batch::LANES;
/// Without `std` there is no batch: one state at a time.
#[cfg(not(feature = "std"))]
pub(crate) const BASELINE_LANES: usize = 1;

/// Lanes of a batch with AVX2: one 256-bit register of `f64`.
#[cfg(any(target_arch = "x86_64", feature = "std"))]
pub(crate) const AVX2_LANES: usize = 4;

/// Which instance of generic code runs. Distinct types give distinct instances of the generated
/// kernels (and of the closures around them), each inlined into its one caller and so compiled
/// for that caller's features. (Measured: with `#[inline(always)]` down to the kernels, the AVX2
/// instance of `control` holds every kernel, the obstacle sum included, and calls no baseline
/// code but the cold diagnosis of a domain error and the library `sin_cos` of an angle beyond
/// the polynomial's range.)
pub(crate) trait Target: Copy {
    /// Whether the instance has `f64` vectors of 256 bits or more, which LLVM's SLP vectoriser
    /// fills across the links: the controller then hands the kernels its links by column
    /// (`controller::LinkColumns`).
    const WIDE_VECTORS: bool;
}

/// [`Isa::Baseline`]'s instance.
#[derive(Clone, Copy)]
struct OnBaseline;

impl Target for OnBaseline {
    const WIDE_VECTORS: bool = cfg!(target_feature = "avx");
}

/// [`Isa::Avx2Fma`]'s instance. A build whose target has AVX2 and FMA (`-C target-cpu=native` on
/// most x86-64 CPUs) compiles the baseline for them already, with the same lanes: there
/// [`OnBaseline`] serves both, as one instance, and this module is left out. (Two, inlined side
/// by side into one caller, spilled more: measured with `FLAVORS=native`, the batch at 2:1 and
/// 4:4 took 0.43× and 0.44× SymPy-C's time, against 0.32× and 0.25× with one.)
#[cfg(all(
    target_arch = "x86_64",
    not(all(target_feature = "avx2", target_feature = "fma"))
))]
mod avx2_fma {
    use super::{AVX2_LANES, Target, Work};

    /// The instance's marker type, made only in [`run`].
    #[derive(Clone, Copy)]
    struct OnAvx2Fma;

    impl Target for OnAvx2Fma {
        const WIDE_VECTORS: bool = true;
    }

    /// `work` on `argument`, compiled with AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn run<K: Work>(work: K, argument: K::Argument) -> K::Output {
        work.run::<_, AVX2_LANES>(argument, OnAvx2Fma)
    }
}

/// Code to be compiled once per instruction set: a generic closure. Its `run` must be
/// `#[inline(always)]`, and so must everything hot that it calls, so that it is compiled into the
/// `#[target_feature]` function that calls it.
pub(crate) trait Work {
    /// What the work returns.
    type Output;
    /// A scalar handed to the instance beside the work, in a register: `self`, over two words,
    /// is passed through memory, and a value read back from there waits on the store. The
    /// evaluation of a state takes its angle θ this way, since its longest chain of operations
    /// starts from θ (`sin_cos`, then the obstacle terms). Measured side by side (`control`,
    /// functions aligned in both builds, two builds of each): 1:1 0.685 → 0.665 and
    /// 0.696 → 0.657, 2:1 0.645 → 0.617, 2:4 0.609 → 0.577, 1:4 −0.02, 3:x and 4:x −0.01;
    /// 6:1 +0.016.
    type Argument: Copy;
    /// Whether a build whose own target has AVX2 and FMA (one instance, [`OnBaseline`]) calls
    /// the work out of line, as the default build calls [`Isa::Avx2Fma`]'s instance, rather than
    /// inlining it into its caller.
    const OUT_OF_LINE: bool = false;
    /// Does the work as `target`'s instance, with batches of `W` lanes.
    fn run<T: Target, const W: usize>(self, argument: Self::Argument, target: T) -> Self::Output;
}

/// An [`Isa`] that this CPU runs: the only way to [`run`](Detected::run) code for one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Detected(Isa);

impl Detected {
    /// `isa` if this CPU runs it, else the baseline.
    pub(crate) fn new(isa: Isa) -> Detected {
        Detected(isa.available_or_baseline())
    }

    /// What a new controller runs: [`Isa::detect`] with `std`; without it, the best instruction
    /// set that the build targets.
    pub(crate) fn best() -> Detected {
        #[cfg(feature = "std")]
        return Detected(Isa::detect());
        #[cfg(not(feature = "std"))]
        return Detected::new(Isa::Avx2Fma);
    }

    /// The instruction set.
    pub(crate) fn isa(self) -> Isa {
        self.0
    }

    /// Runs `work` on `argument`, compiled for the instruction set.
    #[inline(always)]
    pub(crate) fn run<K: Work>(self, work: K, argument: K::Argument) -> K::Output {
        #[cfg(all(
            target_arch = "x86_64",
            not(all(target_feature = "avx2", target_feature = "fma"))
        ))]
        if self.0 == Isa::Avx2Fma {
            // SAFETY: a `Detected` holds `Isa::Avx2Fma` only if `Isa::is_available` found AVX2
            // and FMA on this CPU, or in the build's target features (`Detected::new`; `best`
            // takes `Isa::detect`'s answer, which is `available_or_baseline`'s).
            return unsafe { avx2_fma::run(work, argument) };
        }
        if ONE_WIDE_INSTANCE && K::OUT_OF_LINE {
            return run_out_of_line(work, argument);
        }
        work.run::<_, BASELINE_LANES>(argument, OnBaseline)
    }
}

/// Whether the build's own target has AVX2 and FMA, so that [`OnBaseline`] is the one instance.
const ONE_WIDE_INSTANCE: bool = cfg!(all(
    target_arch = "x86_64",
    target_feature = "avx2",
    target_feature = "fma"
));

/// `work` on `argument` as [`OnBaseline`]'s instance, in a function of its own
/// ([`Work::OUT_OF_LINE`]).
#[inline(never)]
fn run_out_of_line<K: Work>(work: K, argument: K::Argument) -> K::Output {
    work.run::<_, BASELINE_LANES>(argument, OnBaseline)
}
