//! What the master hands to the controller every period, as plain data.

use super::config::SERVO_COUNT;
use super::error::ErrorKind;
use brail_protocol::StatusError;

/// Registers 36..=41 of one servo as received, little-endian: Present Position (36–37),
/// Present Speed (38–39), Present Load (40–41) (\[EM\] control table, RAM area). The
/// firmware's `joints` module turns them into joint angles, rates and torques.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ServoRegisters(pub [u8; 6]);

impl ServoRegisters {
    /// Present Position, 0–1023 ticks of 300°/1023 (\[EM\] *Present Position*).
    pub fn present_position(&self) -> u16 {
        let [a, b, ..] = self.0;
        u16::from_le_bytes([a, b])
    }

    /// Present Speed, bit 10 = CW, 0.111 rpm per unit (\[EM\] *Present Speed*).
    pub fn present_speed(&self) -> u16 {
        let [_, _, a, b, ..] = self.0;
        u16::from_le_bytes([a, b])
    }

    /// Present Load, bit 10 = CW, 1/1023 of the maximum torque (\[EM\] *Present Load*).
    pub fn present_load(&self) -> u16 {
        let [.., a, b] = self.0;
        u16::from_le_bytes([a, b])
    }
}

/// Error counts of one servo since start-up (saturating).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ServoCounters {
    /// Attempts without any reply.
    pub timeouts: u16,
    /// Attempts whose reply did not decode (checksum, framing).
    pub corrupt: u16,
    /// Attempts answered by a packet that did not fit (wrong ID or length).
    pub unexpected: u16,
    /// Attempts the servo refused (range, instruction, or its own checksum error).
    pub rejected: u16,
    /// Retries made.
    pub retries: u16,
    /// Periods in a row without valid feedback (0 after a good read).
    pub consecutive_silent: u8,
}

impl ServoCounters {
    /// Counts one failed attempt of the given kind.
    pub fn count(&mut self, kind: ErrorKind) {
        let slot = match kind {
            ErrorKind::Timeout => &mut self.timeouts,
            ErrorKind::Corrupt => &mut self.corrupt,
            ErrorKind::Unexpected => &mut self.unexpected,
            ErrorKind::Rejected => &mut self.rejected,
            _ => return,
        };
        *slot = slot.saturating_add(1);
    }
}

/// A latched bus fault: the master has broadcast Torque Enable = 0 and sends no more
/// commands until [`BusMaster::clear_fault`](super::BusMaster::clear_fault).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BusFault {
    /// A servo gave no valid feedback for `periods` consecutive periods.
    ServoSilent {
        /// Its ID.
        id: u8,
        /// How many periods.
        periods: u8,
        /// The period in which the fault was raised.
        at_period: u32,
    },
    /// The UART or the direction pin failed.
    Hardware {
        /// What failed.
        kind: ErrorKind,
        /// The period in which the fault was raised.
        at_period: u32,
    },
}

/// One period's feedback, per servo in the order of [`BusConfig::ids`](super::BusConfig).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BusReport {
    /// Period number since start-up (0 for the first).
    pub period: u32,
    /// Registers 36..=41 as received this period, `None` if the servo gave no valid reply.
    pub feedback: [Option<ServoRegisters>; SERVO_COUNT],
    /// Latest Present Voltage (42), 0.1 V, `None` until first read.
    pub voltage: [Option<u8>; SERVO_COUNT],
    /// Latest Present Temperature (43), °C, `None` until first read.
    pub temperature: [Option<u8>; SERVO_COUNT],
    /// The error byte of each servo's latest reply (voltage, angle limit, overheating,
    /// overload conditions).
    pub alarms: [StatusError; SERVO_COUNT],
    /// Error counts since start-up.
    pub errors: [ServoCounters; SERVO_COUNT],
    /// The latched fault, if any.
    pub fault: Option<BusFault>,
    /// Microseconds from the period's first byte to the end of its last reply.
    pub read_time_us: u32,
    /// When each servo's last READ request of the period was out (its last stop bit), µs
    /// after the period's start ([`BusMaster::period_start_us`](super::BusMaster)); valid
    /// where `feedback` is.
    pub request_us: [u16; SERVO_COUNT],
}

impl BusReport {
    /// A report with nothing in it.
    pub const fn empty() -> Self {
        BusReport {
            period: 0,
            feedback: [None; SERVO_COUNT],
            voltage: [None; SERVO_COUNT],
            temperature: [None; SERVO_COUNT],
            alarms: [StatusError::NONE; SERVO_COUNT],
            errors: [ServoCounters {
                timeouts: 0,
                corrupt: 0,
                unexpected: 0,
                rejected: 0,
                retries: 0,
                consecutive_silent: 0,
            }; SERVO_COUNT],
            fault: None,
            read_time_us: 0,
            request_us: crate::joints::NOMINAL_REQUEST_US,
        }
    }

    /// The registers as the control loop takes them ([`crate::io::ServoReadings`]): the
    /// feedback words assembled, the voltages as last read.
    pub fn servo_readings(&self) -> crate::io::ServoReadings {
        crate::io::ServoReadings {
            feedback: self.feedback.map(|r| {
                r.map(|r| crate::io::ServoFeedback {
                    present_position: r.present_position(),
                    present_speed: r.present_speed(),
                    present_load: r.present_load(),
                })
            }),
            voltage: self.voltage,
            request_us: self.request_us,
        }
    }

    /// The supply voltage the controller should compensate for: the mean of the servos'
    /// latest readings, in volts (`None` before any reading).
    pub fn supply_voltage(&self) -> Option<f32> {
        let (sum, n) = self
            .voltage
            .iter()
            .flatten()
            .fold((0u32, 0u32), |(s, n), &v| (s + v as u32, n + 1));
        (n > 0).then(|| sum as f32 * 0.1 / n as f32)
    }
}
