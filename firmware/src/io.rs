//! What one control period consumes and produces, as raw RX-64 register values, and the
//! trait through which the loop talks to the servos.
//!
//! The bus master (another module) produces [`PeriodInput`] from the status packets of one
//! period and consumes [`PeriodOutput`]: the six Moving Speed values go into one SYNC_WRITE
//! at address 32, the torque request into Torque Enable (24). Register numbers are those of
//! the RX-64 control table (\[EM\] / \[UM\] §3-4, `brail_protocol::control_table`).

use crate::joints::SERVO_COUNT;
use crate::supervisor::FaultFlags;
use crate::telemetry::TelemetryRecord;

/// Present Position, Present Speed and Present Load of one servo, registers 36–41, exactly
/// as the RX-64 reports them (little-endian words already assembled).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ServoFeedback {
    /// Present Position (36–37): 0–1023 over 300°, 512 = centre.
    pub present_position: u16,
    /// Present Speed (38–39): bits 0–9 magnitude in 0.111 rpm, bit 10 set = CW.
    pub present_speed: u16,
    /// Present Load (40–41): bits 0–9 magnitude in 1/1023 of the available torque, bit 10 = CW.
    pub present_load: u16,
}

/// Everything the servos told the controller this period, indexed like the calibration
/// table ([`crate::joints::CALIBRATION`]), not by ID.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ServoReadings {
    /// Registers 36–41 per servo; `None` = no (valid) reply this period.
    pub feedback: [Option<ServoFeedback>; SERVO_COUNT],
    /// Present Voltage (42, 0.1 V) per servo, when it was read this period (the bus master
    /// may read it only every few periods); `None` = not read this period.
    pub voltage: [Option<u8>; SERVO_COUNT],
    /// When the READ that gave each servo's feedback had reached it (its request's last stop
    /// bit), µs after the period's time stamp ([`PeriodInput::time_us`]): its registers are
    /// those of its last control tick before ([`crate::joints::REGISTER_AGE_US`]). The bus
    /// master measures them (a slower master, a retry: later); without them, the nominal
    /// schedule ([`crate::joints::NOMINAL_REQUEST_US`], the default).
    pub request_us: [u16; SERVO_COUNT],
}

impl Default for ServoReadings {
    /// No feedback, no voltage, the nominal request times.
    fn default() -> Self {
        ServoReadings {
            feedback: [None; SERVO_COUNT],
            voltage: [None; SERVO_COUNT],
            request_us: crate::joints::NOMINAL_REQUEST_US,
        }
    }
}

/// An operator request, delivered with one period's input.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Command {
    /// Nothing new.
    #[default]
    None,
    /// Torque on, move slowly to the gait's initial posture, then hold it (phase Ready).
    StandUp,
    /// Start the jump (accepted in Ready, or Standing on the initial posture).
    Jump,
    /// Torque off now (phase Idle).
    Stop,
    /// Leave the Fault phase for Idle (faults are re-checked from the next period on).
    ClearFaults,
}

/// One period's input.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PeriodInput {
    /// When these registers were sampled, µs, from a free-running clock of the caller
    /// (wrapping; only differences are used). The nominal period is 10 ms.
    pub time_us: u32,
    pub servos: ServoReadings,
    pub command: Command,
}

/// Torque Enable (register 24) request for all six servos.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum TorqueRequest {
    /// Write Torque Enable = 1 (once; keeping it on needs no traffic) and the wheel commands.
    Enable,
    /// Write Torque Enable = 0: the servos go limp. The wheel commands are all 0 then.
    Disable,
}

/// What the bus master writes this period.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ActuatorCommand {
    /// Servo IDs, in calibration-table order (the SYNC_WRITE entries).
    pub ids: [u8; SERVO_COUNT],
    /// Moving Speed (32–33) in wheel mode: 0–1023 CCW, 1024–2047 CW, 1/1023 of the
    /// available torque ([UM] §3-4-3).
    pub moving_speed: [u16; SERVO_COUNT],
    pub torque: TorqueRequest,
}

impl ActuatorCommand {
    /// The six Moving Speed values the SYNC_WRITE carries: wheel-mode 0 (no torque) while
    /// the torque is off, so a bus master that only sends Moving Speed goes limp as well.
    pub fn wheel_commands(&self) -> [u16; SERVO_COUNT] {
        match self.torque {
            TorqueRequest::Enable => self.moving_speed,
            TorqueRequest::Disable => [0; SERVO_COUNT],
        }
    }
}

/// One period's output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodOutput {
    pub actuator: ActuatorCommand,
    /// The per-cycle record (also the replay log).
    pub telemetry: TelemetryRecord,
    /// Latched faults (any one turns the torque off).
    pub faults: FaultFlags,
}

/// The servos as the control loop sees them. The bus master implements it over RS-485
/// (READ/SYNC_WRITE); host-sim implements it in memory over the simulated plant, so the
/// loop closes before the bus exists. Readings never fail as a whole: a servo that did not
/// answer is `None`, and the loop's supervisor decides what that means.
pub trait ServoInterface {
    /// Why a write did not go out.
    type Error: core::fmt::Debug;
    /// Samples registers 36–41 (and, when due, 42) of the servos `ids`, in that order.
    fn read(&mut self, ids: &[u8; SERVO_COUNT]) -> ServoReadings;
    /// Sends the period's commands (Torque Enable when it changes, the SYNC_WRITE of Moving
    /// Speed every period).
    fn write(&mut self, command: &ActuatorCommand) -> Result<(), Self::Error>;
}

/// The operator of an unattended jump (the MCU images, the host byte-level jump): StandUp at
/// the first period, then Jump every period while the firmware is Ready — it refuses the
/// jump until the robot is on the posture and at rest — until it has taken off.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JumpOperator {
    stood_up: bool,
    /// The jump has been taken (or is not to be asked for: [`Self::standing`]).
    jumped: bool,
}

impl JumpOperator {
    /// StandUp at the first period, and no jump: the robot stands on its posture (a first
    /// power-up on the bench; the ATmega128's `stand` image, whose periods in the loop are
    /// the standing robot's, hil-tests mcu.rs).
    pub fn standing() -> Self {
        JumpOperator {
            stood_up: false,
            jumped: true,
        }
    }

    /// The command for the period in which the firmware is in `phase` (before it runs).
    pub fn command(&mut self, phase: crate::supervisor::Phase) -> Command {
        use crate::supervisor::Phase;
        if !self.stood_up {
            self.stood_up = true;
            return Command::StandUp;
        }
        self.jumped |= phase == Phase::Takeoff;
        if !self.jumped && phase == Phase::Ready {
            return Command::Jump;
        }
        Command::None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::supervisor::Phase;

    #[test]
    fn the_operator_stands_up_then_asks_for_the_jump_until_takeoff() {
        let mut op = JumpOperator::default();
        assert_eq!(op.command(Phase::Idle), Command::StandUp);
        assert_eq!(op.command(Phase::StandUp), Command::None);
        assert_eq!(op.command(Phase::Ready), Command::Jump);
        assert_eq!(
            op.command(Phase::Ready),
            Command::Jump,
            "refused: asked again"
        );
        assert_eq!(op.command(Phase::Takeoff), Command::None);
        // Back in Ready after the jump (e.g. Standing → Ready never happens; a second
        // Ready must not start a second jump).
        assert_eq!(op.command(Phase::Ready), Command::None);
    }

    #[test]
    fn wheel_commands_are_zero_while_the_torque_is_off() {
        let mut c = ActuatorCommand {
            ids: [1, 2, 3, 4, 5, 6],
            moving_speed: [5, 1029, 0, 7, 1023, 2047],
            torque: TorqueRequest::Enable,
        };
        assert_eq!(c.wheel_commands(), c.moving_speed);
        c.torque = TorqueRequest::Disable;
        assert_eq!(c.wheel_commands(), [0; SERVO_COUNT]);
    }

    #[test]
    fn the_standing_operator_stands_up_and_never_asks_for_the_jump() {
        let mut op = JumpOperator::standing();
        assert_eq!(op.command(Phase::Idle), Command::StandUp);
        for phase in [Phase::StandUp, Phase::Ready, Phase::Ready] {
            assert_eq!(op.command(phase), Command::None, "{phase:?}");
        }
    }
}
