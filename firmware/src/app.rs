//! The product loop every board image runs, written once: the bus master's start-up, then
//! every 10 ms tick the six READs, [`Firmware::period`] between the timing-pin edges
//! (feedback decoded → commands encoded), the SYNC_WRITE of Moving Speed and the period's
//! telemetry record. Operator commands follow [`JumpOperator`].
//!
//! A board provides the bus master (its UART, direction pin and clock) and a [`Board`]: the
//! tick, the timing pin and the telemetry port.

use crate::bus::{BusMaster, Clock, StartupError};
use crate::gait::{Gait, GaitTable, PRODUCT_DEFAULT_F32};
use crate::io::{JumpOperator, PeriodInput};
use crate::model::params::{ParamsTable, AS_BUILT_F32};
use crate::model::Params;
use crate::telemetry::TelemetryRecord;
use crate::{Firmware, FirmwareConfig};
use core::cell::Cell;
use embedded_hal::digital::OutputPin;
use embedded_io::{Read, ReadReady, Write};

/// Telemetry marker of a start-up refusal, followed by the servo's ID (no record starts with
/// it: records begin with their sequence number's low byte only after start-up).
pub const STARTUP_REFUSED: u8 = 0xEE;

/// The 100 Hz tick count a board keeps from its timer's period flag (polled, so the firmware
/// needs no interrupt handler): every board's `TickClock` counts with one of these.
#[derive(Debug, Default)]
pub struct TickCount {
    /// Ticks since start (wrapping): the coarse part of the µs clock.
    ticks: Cell<u32>,
    /// Ticks not yet waited for.
    pending: Cell<u32>,
}

impl TickCount {
    pub const fn new() -> Self {
        TickCount {
            ticks: Cell::new(0),
            pending: Cell::new(0),
        }
    }

    /// One timer period passed (its flag was seen and cleared).
    pub fn tick(&self) {
        self.ticks.set(self.ticks.get().wrapping_add(1));
        self.pending.set(self.pending.get().saturating_add(1));
    }

    /// Ticks since start, wrapping.
    pub fn ticks(&self) -> u32 {
        self.ticks.get()
    }

    /// Takes the pending ticks, if any: true if more than one passed since the last take (the
    /// last period overran).
    pub fn take(&self) -> Option<bool> {
        let n = self.pending.replace(0);
        (n > 0).then_some(n > 1)
    }

    /// Forgets the pending ticks (those that passed during start-up).
    pub fn discard(&self) {
        self.pending.set(0);
    }

    /// Blocks until a tick is pending, running `poll` (the board's timer-flag check, which
    /// calls [`Self::tick`]) meanwhile; true if more than one passed (the last period overran).
    pub fn wait(&self, mut poll: impl FnMut()) -> bool {
        loop {
            if let Some(overran) = self.take() {
                return overran;
            }
            poll();
        }
    }
}

/// A board's 100 Hz tick: its timer's period flag, polled into a [`TickCount`] (every board
/// implements `poll` and `count`; the waits are the same on all).
pub trait TickSource {
    /// The board's tick count.
    fn count(&self) -> &TickCount;

    /// Counts a timer period if its flag is set (and clears the flag); true if it was.
    fn poll(&self) -> bool;

    /// Blocks until the next tick, polling; true if more than one passed since the last
    /// call (the last period overran).
    fn wait_tick(&self) -> bool {
        self.count().wait(|| {
            self.poll();
        })
    }

    /// Forgets the ticks not yet waited for (those that passed during start-up).
    fn discard_ticks(&self) {
        self.poll();
        self.count().discard();
    }
}

/// What the loop needs from the board besides the bus.
pub trait Board {
    /// The board's 100 Hz tick.
    type Ticks: TickSource;
    fn ticks(&self) -> &Self::Ticks;
    /// Drives the compute-time pin: high for exactly the compute part of a period, from the
    /// decoded feedback to the encoded commands.
    fn timing_pin(&mut self, high: bool);
    /// Drives the prediction pin: high while the firmware, after the commands are written,
    /// predicts the motion they give for the next period ([`Firmware::period_sending`]).
    fn prediction_pin(&mut self, high: bool);
    /// Sends bytes on the telemetry port (blocking until they are queued).
    fn telemetry(&mut self, bytes: &[u8]);
}

/// The product's compile-time tables, which start-up turns into the firmware's model and
/// gait: the robot as built (Table I and the rotors) and the default gait
/// (gaits/default.toml). A board gives them to the loop through a function, so that it may
/// keep them where they cost no RAM and copy them into the start-up frame alone: the
/// ATmega128 holds every constant in RAM unless it is read from flash with LPM
/// (`boards/atmega128`, `startup_tables`; docs/firmware.md §10, round 11).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartupTables {
    pub params: ParamsTable,
    pub gait: GaitTable,
}

/// The product's tables.
pub const STARTUP_TABLES: StartupTables = StartupTables {
    params: AS_BUILT_F32,
    gait: PRODUCT_DEFAULT_F32,
};

/// [`STARTUP_TABLES`] as they are, for boards whose constants are in flash.
pub fn compiled_tables() -> StartupTables {
    STARTUP_TABLES
}

/// Start-up, then the 100 Hz loop for ever. Returns only if start-up refuses, after sending
/// [`STARTUP_REFUSED`] and the servo's ID on the telemetry port; the bus is released then
/// (the master lowers DE after every transmission), so the caller halts.
pub fn run<U, D, C, B>(bus: &mut BusMaster<U, D, C>, board: &mut B) -> StartupError<U::Error>
where
    U: Read + Write + ReadReady,
    D: OutputPin,
    C: Clock,
    B: Board,
{
    run_with(bus, board, compiled_tables, |_| {}, JumpOperator::default())
}

/// [`run`] with the start-up tables from `tables`, the product configuration changed by
/// `adjust` (the ATmega128's tables in flash, and its path measurement, which tolerates
/// overruns: docs/firmware.md §10) and the commands of `operator` (the jump's, or
/// [`JumpOperator::standing`]). Functions, not values: the tables and the ~230-byte
/// configuration are made inside [`product_firmware_with`]'s frame and do not stay in the
/// loop's.
pub fn run_with<U, D, C, B>(
    bus: &mut BusMaster<U, D, C>,
    board: &mut B,
    tables: fn() -> StartupTables,
    adjust: fn(&mut FirmwareConfig),
    mut operator: JumpOperator,
) -> StartupError<U::Error>
where
    U: Read + Write + ReadReady,
    D: OutputPin,
    C: Clock,
    B: Board,
{
    if let Err(e) = bus.start() {
        board.telemetry(&[STARTUP_REFUSED, e.id]);
        return e;
    }
    let mut fw = product_firmware_with(tables, adjust);
    board.ticks().discard_ticks();
    loop {
        // An overrun shows in the firmware's own clock check (`FaultFlags::OVERRUN`).
        let _ = board.ticks().wait_tick();
        period(bus, &mut fw, &mut operator, board);
    }
}

/// The controller of the robot as built (`Params::as_built`) with the product's gait
/// (`Gait::product_default`, gaits/default.toml), from the compile-time f32 tables, built in its own frame: the start-up config
/// and gait (~460 B) would otherwise stay in the caller's frame beside `Firmware` for the
/// whole run (the ATmega128's 4 KB of RAM, docs/firmware.md §10).
pub fn product_firmware() -> Firmware {
    product_firmware_with(compiled_tables, |_| {})
}

/// [`product_firmware`] from the tables `tables` gives, its configuration changed by
/// `adjust`.
#[inline(never)]
pub fn product_firmware_with(
    tables: fn() -> StartupTables,
    adjust: fn(&mut FirmwareConfig),
) -> Firmware {
    let (params, gait) = startup_model(tables);
    let mut config = FirmwareConfig::default();
    adjust(&mut config);
    Firmware::new(config, &params, gait)
}

/// The parameters and the gait of the tables `tables` gives. Out of line: the tables (256
/// bytes) are gone from the stack before `Firmware::new` runs, the deepest part of start-up
/// (on the ATmega128, held beside it they put start-up's stack peak 223 B deeper; start-up
/// is then its deepest path, ≈ 200 B deeper than the periods').
#[inline(never)]
fn startup_model(tables: fn() -> StartupTables) -> (Params<f32>, Gait<f32>) {
    let t = tables();
    (
        Params::from_f32_table(&t.params),
        Gait::from_f32_table(&t.gait),
    )
}

/// One period: READs, the compute part between the timing-pin edges, SYNC_WRITE, the
/// prediction for the next period between the prediction pin's edges, telemetry. The commands
/// go out before the prediction is made: that is 15–35 k cycles less between the READs and the
/// SYNC_WRITE on the ATmega128 (docs/firmware.md §10, round 17).
/// Out of line: its readings, output and record then share one frame below the loop's.
#[inline(never)]
pub fn period<U, D, C, B>(
    bus: &mut BusMaster<U, D, C>,
    fw: &mut Firmware,
    operator: &mut JumpOperator,
    board: &mut B,
) where
    U: Read + Write + ReadReady,
    D: OutputPin,
    C: Clock,
    B: Board,
{
    let input = read_input(bus, fw, operator);
    board.timing_pin(true);
    let out = fw.period_sending(&input, |actuator| {
        let wheel = actuator.wheel_commands();
        board.timing_pin(false);
        // A failed write latches a bus fault inside the master (torque off from then on).
        let _ = bus.write_commands(&wheel);
        board.prediction_pin(true);
    });
    board.prediction_pin(false);
    send_telemetry(board, &out.telemetry);
}

/// The READs of a period as the firmware's input (the registers alone: the bus report stays
/// in the master). Out of line, as is [`send_telemetry`]: the readings and the encoded record
/// then do not share the frame that is live during `Firmware::period`, on the ATmega128's
/// deepest stack path.
#[inline(never)]
fn read_input<U, D, C>(
    bus: &mut BusMaster<U, D, C>,
    fw: &Firmware,
    operator: &mut JumpOperator,
) -> PeriodInput
where
    U: Read + Write + ReadReady,
    D: OutputPin,
    C: Clock,
{
    // The period's time stamp is the master's own start of its READs: the request times it
    // reports are counted from it.
    let servos = bus.read_readings();
    PeriodInput {
        time_us: bus.period_start_us(),
        servos,
        command: operator.command(fw.phase()),
    }
}

#[inline(never)]
fn send_telemetry<B: Board>(board: &mut B, record: &TelemetryRecord) {
    board.telemetry(&record.to_bytes());
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::bus::probe::{NullHardware, SteppingClock};
    use crate::bus::BusConfig;
    use crate::telemetry::RECORD_LEN;
    use std::vec::Vec;

    #[derive(Debug, PartialEq, Eq)]
    enum Event {
        Pin(bool),
        Prediction(bool),
        Telemetry(usize, Option<u8>),
    }

    /// A tick at every poll.
    #[derive(Default)]
    struct EveryPoll(TickCount);

    impl TickSource for EveryPoll {
        fn count(&self) -> &TickCount {
            &self.0
        }
        fn poll(&self) -> bool {
            self.0.tick();
            true
        }
    }

    #[derive(Default)]
    struct Recorder(Vec<Event>, EveryPoll);

    impl Board for Recorder {
        type Ticks = EveryPoll;
        fn ticks(&self) -> &EveryPoll {
            &self.1
        }
        fn timing_pin(&mut self, high: bool) {
            self.0.push(Event::Pin(high));
        }
        fn prediction_pin(&mut self, high: bool) {
            self.0.push(Event::Prediction(high));
        }
        fn telemetry(&mut self, bytes: &[u8]) {
            self.0
                .push(Event::Telemetry(bytes.len(), bytes.first().copied()));
        }
    }

    fn master() -> BusMaster<NullHardware, NullHardware, SteppingClock> {
        let clock = SteppingClock(core::cell::Cell::new(0));
        BusMaster::new(NullHardware, NullHardware, clock, BusConfig::default())
    }

    #[test]
    fn a_refused_start_up_sends_the_marker_and_returns() {
        let mut board = Recorder::default();
        let e = run(&mut master(), &mut board);
        assert_eq!(board.0, [Event::Telemetry(2, Some(STARTUP_REFUSED))]);
        assert_eq!(e.id, BusConfig::default().ids[0]);
    }

    #[test]
    fn a_period_brackets_the_compute_part_and_the_prediction_then_sends_one_record() {
        let mut board = Recorder::default();
        let mut fw = Firmware::new(
            FirmwareConfig::default(),
            &Params::as_built(),
            Gait::table_ii(),
        );
        let mut operator = JumpOperator::default();
        let mut bus = master();
        period(&mut bus, &mut fw, &mut operator, &mut board);
        assert_eq!(board.0.len(), 5);
        assert_eq!(
            board.0[..4],
            [
                Event::Pin(true),
                Event::Pin(false),
                Event::Prediction(true),
                Event::Prediction(false)
            ]
        );
        assert!(matches!(board.0[4], Event::Telemetry(RECORD_LEN, _)));
    }

    #[test]
    fn a_tick_count_reports_overruns_and_forgets_on_discard() {
        let t = TickCount::new();
        assert_eq!(t.take(), None, "nothing pending");
        t.tick();
        assert_eq!(t.take(), Some(false), "one tick: on time");
        t.tick();
        t.tick();
        assert_eq!(t.take(), Some(true), "two ticks: the last period overran");
        t.tick();
        t.discard();
        assert_eq!(t.take(), None);
        assert_eq!(t.ticks(), 4, "the count itself is kept");
        let mut polls = 0;
        let overran = t.wait(|| {
            polls += 1;
            if polls == 3 {
                t.tick();
            }
        });
        assert_eq!(
            (overran, polls),
            (false, 3),
            "waits until the poll sees the tick"
        );
    }
}
