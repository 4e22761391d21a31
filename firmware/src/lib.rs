//! # wmr-firmware — a wmr controller closing the loop alone on a Cortex-M4F
//!
//! Each binary — `pd`, `ct`, `nn` (the seed study's three controllers), `gt` (the NN gain
//! tuning, `nn_gain_tuning`) and `mpc` (the MPC with wmr-core's active-set QP solver, behind the
//! PD wheel loops), one per controller so that `size` of each ELF gives its flash and RAM —
//! builds its closed loop with [`SeedLine::closed_loop`] (the seed's line experiment,
//! the built-in `line` scenario's set-up) and hands it to [`run`], which runs it for [`TICKS`]
//! control periods on the chip, in QEMU's `mps2-an386` (a Cortex-M4F at [`CORE_CLOCK_HZ`]), and
//! reports over semihosting. The scalar type is [`Scalar`]: `f32` (the FPU's precision), or
//! `f64` with the feature `f64`. A sixth, `mpc_horizons`, times the MPC against its horizon on
//! a figure-eight with [`start`] and [`timed_ticks`] (its own docs give its output).
//!
//! ## The loop
//!
//! SysTick interrupts at [`TICK_HZ`] (1 ms, the scenario's control period). At every tick,
//! `k = 0 … TICKS−1`, `t = k T_c`:
//!
//! 1. the core sleeps in `WFI` until the tick's interrupt;
//! 2. it builds the controller's input from the (exact, noise-free) state of its on-chip copy
//!    of the robot and the reference at `t` ([`ClosedLoop::input`]);
//! 3. it calls the controller's [`Controller::step`] once — **the only code that is timed**;
//! 4. [`ClosedLoop::advance`] adds the position error `‖A − p_r‖` at `t` to the RMS sum and
//!    integrates the true plant (the rigid robot with ideal torque actuators) over the period
//!    with one RK4 step of `h = T_c`, the torques held — the arithmetic of `wmr-sim`'s
//!    `Rk4Plant<true>` without disturbances; a non-finite state or a command other than
//!    wheel torques stops the firmware with a non-zero exit status.
//!
//! After the last period the final error is taken at `t = TICKS·T_c` = 10 s; the RMS covers
//! the ticks `0 … TICKS−1`, i.e. `[0, 10 s)`, as `wmr-sim`'s metrics do. Then one line per
//! result is printed ([`run`] documents the format) and the firmware exits through
//! semihosting with status 0, or 1 on divergence, controller fault, overrun or panic.
//!
//! The host runs the same [`ClosedLoop`] (`crates/wmr-sim/tests/sim/firmware.rs`, which also
//! builds and runs this firmware): IEEE arithmetic in the same order on both, so the f64 build's
//! results equal the host's f64 bit for bit, and those equal `wmr run` on `line.toml` (checked
//! from its CSV log). A result that drifts from the host's after a change to the core is a
//! change of arithmetic, not emulation noise.
//!
//! ## What the instruction count measures, and its limits
//!
//! QEMU runs with `-icount shift=0`: virtual time advances exactly 1 ns per executed guest
//! instruction, whatever the instruction. SysTick counts core-clock periods of *virtual* time
//! (40 ns at 25 MHz), so `Δcount × 40` is the number of instructions executed between two reads
//! of its current-value register, to within one count (±40 instructions). [`calibrate`]
//! checks this against code of known length; [`check_clock`] checks the clock against the
//! FPGA's own 100 Hz counter.
//!
//! Instructions are not cycles of a real Cortex-M4F. On silicon: `VDIV`/`VSQRT` take 14
//! cycles, loads 2 (1 when pipelined), taken branches refill the 3-stage pipeline (1–3
//! cycles), integer division 2–12, and code running from flash at 168 MHz (e.g. an STM32F4)
//! waits 5 wait states on every miss of the ART accelerator. In the `f64` build every f64
//! operation is a call into compiler-builtins' soft-float routines (tens of integer
//! instructions each; the M4F's FPU is single precision), and `libm`'s `exp`, `sincos`,
//! `atan2`, `sqrt` are f64 software too. The counts are therefore a
//! reproducible *work* measure for comparing controllers and builds, not a prediction of
//! microseconds on a given chip. Run to run, the mean varies by a fraction of an instruction
//! and the max/min by one count: with icount's default `sleep=on` a wake-up from WFI lands at
//! a host-dependent point of the 40 ns grid (with `sleep=off` the counts repeat exactly, but
//! see [`check_clock`]). The measurement includes a few instructions around the call (the
//! second read's address, the command's store) and, for a step longer than a period, the
//! SysTick handler; it excludes everything else of the loop (reference, error, plant).

#![no_std]
#![deny(missing_docs)]

use core::hint::black_box;
use core::sync::atomic::{compiler_fence, AtomicU32, Ordering};

use cortex_m::peripheral::{syst::SystClkSource, DCB, DWT, SYST};
use cortex_m_rt::{exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hprintln};
use panic_semihosting as _;
#[cfg(doc)]
use wmr_core::closed_loop::SeedLine;
use wmr_core::closed_loop::{ClosedLoop, LoopFault};
use wmr_core::control::Controller;
use wmr_core::real::Real;
use wmr_core::reference::{PreparedLine, Reference};

/// The scalar type of this build: `f32` (the M4F's FPU), or `f64` with the feature `f64`
/// (software floating point: for comparison).
#[cfg(not(feature = "f64"))]
pub type Scalar = f32;
/// The scalar type of this build: `f32` (the M4F's FPU), or `f64` with the feature `f64`
/// (software floating point: for comparison).
#[cfg(feature = "f64")]
pub type Scalar = f64;

/// The firmware's closed loop: the seed's line experiment ([`SeedLine`]) with controller `C`.
pub type Loop<C> = ClosedLoop<Scalar, PreparedLine<Scalar>, C>;

/// Core clock of QEMU's `mps2-an386`, Hz (`SYSCLK_FRQ` of QEMU's `hw/arm/mps2.c`; checked at
/// run time by [`check_clock`]).
pub const CORE_CLOCK_HZ: u32 = 25_000_000;
/// Control rate, Hz: the scenario's `control_period` of 1 ms.
pub const TICK_HZ: u32 = 1_000;
/// SysTick reload value for one tick (SysTick counts `RELOAD + 1` core clocks per period).
pub const RELOAD: u32 = CORE_CLOCK_HZ / TICK_HZ - 1;
/// Control periods run: 10 s of robot time.
pub const TICKS: u32 = 10_000;
/// QEMU's `-icount` shift: each instruction advances virtual time by `2^shift` ns.
pub const ICOUNT_SHIFT: u32 = 0;
/// Instructions per SysTick count: `(1e9 / f_clk) / 2^shift` = 40 at 25 MHz and shift 0.
pub const INSNS_PER_COUNT: u32 = (1_000_000_000 / CORE_CLOCK_HZ) >> ICOUNT_SHIFT;

/// SysTick interrupts seen (one per control period).
static TICK: AtomicU32 = AtomicU32::new(0);

#[exception]
fn SysTick() {
    TICK.fetch_add(1, Ordering::Relaxed);
}

#[exception]
unsafe fn HardFault(ef: &ExceptionFrame) -> ! {
    hprintln!("wmr-firmware status=hardfault pc={:#010x} lr={:#010x}", ef.pc(), ef.lr());
    fail()
}

/// Exits QEMU through semihosting with status 1.
pub fn fail() -> ! {
    debug::exit(debug::EXIT_FAILURE);
    #[allow(clippy::empty_loop)]
    loop {}
}

/// SysTick's current value (a 24-bit down-counter, reloaded with [`RELOAD`] at each tick).
#[inline(always)]
fn now() -> u32 {
    compiler_fence(Ordering::SeqCst);
    let v = SYST::get_current();
    compiler_fence(Ordering::SeqCst);
    v
}

/// Core clocks from SysTick reading `before` to reading `after`, for intervals shorter than
/// one period: the down-counter may have wrapped (reloaded) once in between.
#[inline(always)]
pub fn elapsed(before: u32, after: u32) -> u32 {
    if after <= before {
        before - after
    } else {
        before + (RELOAD + 1) - after
    }
}

/// Sleeps until the next SysTick interrupt after the one numbered `last`; returns the new
/// count (more than `last + 1` if periods were missed).
#[inline(always)]
fn wait_tick(last: u32) -> u32 {
    loop {
        // With interrupts masked, a tick between the check and WFI still wakes WFI (it is
        // pending), so no tick is slept through.
        cortex_m::interrupt::disable();
        let t = TICK.load(Ordering::Relaxed);
        if t != last {
            // SAFETY: re-enables what this function disabled; no critical section is open.
            unsafe { cortex_m::interrupt::enable() };
            return t;
        }
        cortex_m::asm::wfi();
        // SAFETY: as above.
        unsafe { cortex_m::interrupt::enable() };
    }
}

/// 400 `nop`s (800 bytes of flash), for [`calibrate`] and [`check_dwt`].
#[inline(always)]
fn nops_400() {
    // SAFETY: nops only.
    unsafe { core::arch::asm!(".rept 400", "nop", ".endr", options(nomem, nostack, preserves_flags)) };
}

/// A counted loop of `2 n` instructions (`subs` + `bne` per iteration; `n ≥ 1`).
#[inline(always)]
fn counted_loop(n: u32) {
    // SAFETY: register arithmetic and a local branch only.
    unsafe {
        core::arch::asm!("2:", "subs {0}, {0}, #1", "bne 2b", inout(reg) n => _, options(nomem, nostack));
    }
}

/// Times code of known instruction count with SysTick (right after a tick, so no interrupt
/// falls inside) and prints `expected` vs `measured` instructions, one line per case:
/// back-to-back reads (the reading overhead), 400 straight-line `nop`s, and counted loops of
/// 2 × 10 000 and 2 × 200 000 instructions (the loop count's load, a couple of instructions,
/// comes on top: below the resolution of [`INSNS_PER_COUNT`]). The SysTick must be running
/// with interrupts at [`TICK_HZ`]; every case is shorter than one period.
pub fn calibrate() {
    let mut last = TICK.load(Ordering::Relaxed);
    let mut measure = |name: &str, expected: u32, f: &dyn Fn()| {
        last = wait_tick(last);
        let a = now();
        f();
        let b = now();
        let m = elapsed(a, b) * INSNS_PER_COUNT;
        hprintln!(
            "wmr-firmware calibration case={} expected_insns={} measured_insns={} resolution_insns={}",
            name,
            expected,
            m,
            INSNS_PER_COUNT
        );
    };
    measure("empty", 0, &|| {});
    measure("nop400", 400, &nops_400);
    measure("loop20000", 20_000, &|| counted_loop(black_box(10_000)));
    measure("loop400000", 400_000, &|| counted_loop(black_box(200_000)));
}

/// Whether the DWT cycle counter counts in this machine: enables trace and `CYCCNT`, reads it
/// around 400 `nop`s and prints both readings.
pub fn check_dwt(dcb: &mut DCB, dwt: &mut DWT) {
    dcb.enable_trace();
    let has = DWT::has_cycle_counter();
    dwt.enable_cycle_counter();
    let a = DWT::cycle_count();
    nops_400();
    let b = DWT::cycle_count();
    let works = b.wrapping_sub(a) > 0;
    hprintln!("wmr-firmware dwt has_cycle_counter={} cyccnt_before={} cyccnt_after={} works={}", has, a, b, works);
}

/// Relative tolerance of [`check_clock`] (a wrong clock is off by a factor: 2× for the
/// 12.5 MHz/50 MHz neighbours).
pub const CLOCK_TOLERANCE: f64 = 0.1;
/// SysTick periods [`check_clock`] spans, busy-waiting: 30 counts of the 100 Hz counter, so its
/// resolution (one count) is 3.3 %.
pub const CLOCK_CHECK_PERIODS: u32 = 300;

/// The FPGA's 100 Hz counter of the MPS2 (`CLK100HZ` of the FPGAIO block at 0x4002_8000, which
/// QEMU drives from virtual time, independently of SysTick).
#[inline(always)]
fn fpga_100hz() -> u32 {
    // SAFETY: a read of a read-only FPGAIO register of mps2-an386.
    unsafe { core::ptr::read_volatile(0x4002_8014 as *const u32) }
}

/// Checks [`CORE_CLOCK_HZ`]: if SysTick, reloaded every `CORE_CLOCK_HZ / TICK_HZ` clocks, ticks
/// at [`TICK_HZ`], then [`CLOCK_CHECK_PERIODS`] SysTick periods span a tenth as many counts of
/// the FPGA's 100 Hz counter, which QEMU drives from virtual time. The core busy-waits through
/// them (no `WFI`): virtual time is then exactly 1 ns per instruction, whatever the host is doing.
/// Prints both and returns whether they agree to within [`CLOCK_TOLERANCE`].
///
/// The control loop itself sleeps in `WFI`, and with icount's default `sleep=on` the periods it
/// sleeps through follow the host's clock: each wake-up comes a little late, so over the run the
/// 100 Hz counter runs ahead (0.3–1.2 % on an idle host, 6.5 % on a loaded one). [`run`] prints
/// that ratio as information (`clock_in_loop`); it says nothing about the instruction counts,
/// which are taken while the core runs. With `sleep=off`, QEMU 7.2 makes each period 2 ms.
pub fn check_clock() -> bool {
    let mut last = wait_tick(TICK.load(Ordering::Relaxed));
    let before = fpga_100hz();
    let end = last + CLOCK_CHECK_PERIODS;
    while last != end {
        last = TICK.load(Ordering::Relaxed);
    }
    let got = fpga_100hz().wrapping_sub(before);
    let want = CLOCK_CHECK_PERIODS / (TICK_HZ / 100);
    let ok = (got as f64 - want as f64).abs() <= CLOCK_TOLERANCE * want as f64;
    hprintln!(
        "wmr-firmware clock core_hz={} systick_periods={} fpga_100hz_counts={} expected_counts={} ratio={:.4} ok={}",
        CORE_CLOCK_HZ,
        CLOCK_CHECK_PERIODS,
        got,
        want,
        got as f64 / want as f64,
        ok
    );
    ok
}

/// Instruction counts of a run of [`timed_ticks`].
#[derive(Clone, Copy, Debug)]
pub struct StepCounts {
    /// Mean instructions per `step` call.
    pub mean_insns: f64,
    /// Most instructions of one call.
    pub max_insns: u64,
    /// Fewest instructions of one call.
    pub min_insns: u64,
    /// Ticks the loop missed (see [`run`]).
    pub overruns: u32,
    /// SysTick periods from the first tick to the last.
    pub periods: u32,
}

/// Starts the instruments: DWT check, SysTick at [`TICK_HZ`] with its interrupt,
/// [`calibrate`], [`check_clock`] (a wrong clock exits 1). Call once, before [`timed_ticks`].
pub fn start() {
    let Some(mut cp) = cortex_m::Peripherals::take() else { fail() };
    check_dwt(&mut cp.DCB, &mut cp.DWT);

    let mut syst = cp.SYST;
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(RELOAD);
    syst.clear_current();
    syst.enable_interrupt();
    syst.enable_counter();

    calibrate();
    if !check_clock() {
        // The counts would not be instructions.
        fail();
    }
}

/// Runs `ticks` control periods of `l` (any reference), one per SysTick, timing each `step`
/// call alone (the loop of the [crate docs](crate)); a fault, an unsupported command or a
/// divergence prints its line (labelled `name`) and exits 1.
pub fn timed_ticks<R: Reference<Scalar>, C: Controller<Scalar>>(name: &str, l: &mut ClosedLoop<Scalar, R, C>, ticks: u32) -> StepCounts {
    let scalar = Scalar::NAME;
    let (mut sum_counts, mut max_counts, mut min_counts) = (0u64, 0u32, u32::MAX);
    let mut overruns = 0u32;
    let mut last = wait_tick(TICK.load(Ordering::Relaxed));
    let tick_start = last;

    for _ in 0..ticks {
        let tick = wait_tick(last);
        overruns += tick - last - 1;
        last = tick;

        // Only `step` between the two reads: the input is materialised before, the command
        // after (black_box), so the optimiser cannot move work across the boundary.
        let input = black_box(l.input());
        let c0 = now();
        let command = l.controller.step(&input);
        let command = black_box(command);
        let c1 = now();
        let d = elapsed(c0, c1);
        sum_counts += d as u64;
        max_counts = max_counts.max(d);
        min_counts = min_counts.min(d);

        if let Some(cause) = l.controller.fault() {
            hprintln!("wmr-firmware controller={} scalar={} status=fault t={:.3} cause=\"{}\"", name, scalar, input.t, cause);
            fail();
        }
        match l.advance(command) {
            Ok(()) => {}
            Err(LoopFault::NotTorque { t }) => {
                hprintln!("wmr-firmware controller={} scalar={} status=unsupported_command t={:.3}", name, scalar, t);
                fail()
            }
            Err(LoopFault::Diverged { t, state: x }) => {
                hprintln!(
                    "wmr-firmware controller={} scalar={} status=diverged t={:.3} state=[{:e},{:e},{:e},{:e},{:e}]",
                    name,
                    scalar,
                    t,
                    x[0],
                    x[1],
                    x[2],
                    x[3],
                    x[4]
                );
                fail()
            }
        }
    }
    let per = INSNS_PER_COUNT as u64;
    StepCounts {
        mean_insns: (sum_counts * per) as f64 / f64::from(ticks),
        max_insns: max_counts as u64 * per,
        min_insns: min_counts as u64 * per,
        overruns,
        periods: last - tick_start,
    }
}

/// Runs `l` (built by [`SeedLine::closed_loop`]) for [`TICKS`] periods (the loop of the
/// [crate docs](crate)), prints the results and exits QEMU. `name` labels the output.
///
/// Output, one line each, `key=value` separated by spaces, every line starting with
/// `wmr-firmware`: the DWT check, the calibration cases, the clock check, and the result
///
/// ```text
/// wmr-firmware controller=<name> scalar=<f32|f64> status=ok ticks=10000 t=10.000
///   e_pos_final_m=<{:e}> e_pos_final_bits=<hex of to_bits> e_pos_rms_m=<{:e}> e_pos_rms_bits=<hex>
///   step_insns_mean=<> step_insns_max=<> step_insns_min=<> resolution_insns=40 overruns=<>
///   controller_bytes=<size_of the controller>
/// ```
///
/// (one line), then the in-loop clock ratio (information) and `final_state_bits=[x, y, θ, v, ω]`
/// in hex. A non-finite state prints `status=diverged` with the tick's time and state and
/// exits 1; a command other than wheel torques, a controller fault, or a clock that fails
/// [`check_clock`] also exit 1. `overruns` counts ticks the loop missed; it is reported, not
/// failed on: under `-icount` a step runs at one instruction per ns (1 GHz at one instruction
/// per cycle), and a host that deschedules QEMU during a sleep can make virtual time skip a
/// period, so an overrun here says nothing about a real chip (the instruction counts do).
pub fn run<C: Controller<Scalar>>(name: &str, l: &mut Loop<C>) -> ! {
    start();
    let hz100_start = fpga_100hz();
    let t = timed_ticks(name, l, TICKS);
    // Both counters read less than a period after a tick: `TICKS` periods apart. Information
    // only (see `check_clock`).
    let hz100 = fpga_100hz().wrapping_sub(hz100_start);
    hprintln!(
        "wmr-firmware clock_in_loop systick_periods={} fpga_100hz_counts={} ratio={:.4}",
        t.periods,
        hz100,
        hz100 as f64 * (TICK_HZ / 100) as f64 / t.periods as f64
    );

    let e_final = l.position_error();
    let e_rms = l.rms_position_error();
    let scalar = Scalar::NAME;
    hprintln!(
        "wmr-firmware controller={} scalar={} status=ok ticks={} t={:.3} e_pos_final_m={:e} e_pos_final_bits={:#x} e_pos_rms_m={:e} e_pos_rms_bits={:#x} step_insns_mean={:.1} step_insns_max={} step_insns_min={} resolution_insns={} overruns={} controller_bytes={}",
        name,
        scalar,
        l.ticks(),
        l.time(),
        e_final,
        e_final.to_bits(),
        e_rms,
        e_rms.to_bits(),
        t.mean_insns,
        t.max_insns,
        t.min_insns,
        INSNS_PER_COUNT,
        t.overruns,
        core::mem::size_of::<C>()
    );
    let x = l.state();
    hprintln!(
        "wmr-firmware controller={} final_state_bits=[{:#x},{:#x},{:#x},{:#x},{:#x}]",
        name,
        x[0].to_bits(),
        x[1].to_bits(),
        x[2].to_bits(),
        x[3].to_bits(),
        x[4].to_bits()
    );
    debug::exit(debug::EXIT_SUCCESS);
    #[allow(clippy::empty_loop)]
    loop {}
}
