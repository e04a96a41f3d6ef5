//! `brail serve`: the six emulated RX-64s on a pseudo-terminal or a real serial port, for
//! anything that speaks Dynamixel Protocol 1.0 (the ROBOTIS SDK, a real controller board
//! through a USB–RS485 adapter). Also the bus options of `brail jump --controller ideal-bus`.

use crate::capture::{import::RUN_GAP_S, Capture, Direction};
use crate::hil::{BusSummary, HilConfig, Pacing};
use crate::link::LinkFaults;
use crate::plant::{Plant, PlantConfig};
use crate::servo::{ActuatorParams, Servo, MOUNTING};
use anyhow::{bail, Context, Result};
use brail_firmware::bus::VoltageRead;
use brail_firmware::model::{Model, Params};
use brail_protocol::units;
use clap::Args;
use std::io::{Read, Write};
use std::os::unix::io::RawFd;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Options of the byte-level loop (`brail jump --controller ideal-bus`).
#[derive(Args, Clone, Debug)]
pub struct BusArgs {
    /// Probability that a byte on the wire has a bit flipped.
    #[arg(long, default_value_t = 0.0)]
    pub byte_error_rate: f64,
    /// Seed of the fault generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Actuators as ideal torque sources (lag only): no saturation, no torque–speed line.
    #[arg(long)]
    pub ideal_actuators: bool,
    /// Model the servos' 130 µs motor-control interrupt every 1 ms.
    #[arg(long)]
    pub motor_interrupt: bool,
    /// Servo supply voltage, V (the paper's 6.4 N·m per servo is the 18 V rating).
    #[arg(long, default_value_t = 18.0)]
    pub supply_voltage: f64,
    /// Actuator lag time constant, ms.
    #[arg(long, default_value_t = 4.0)]
    pub lag_ms: f64,
    /// Read the voltage with every READ (extended) or one servo per period (round-robin).
    #[arg(long, value_enum, default_value = "extended")]
    pub voltage_read: VoltageReadArg,
    /// Simulated controller computation time between the reads and the SYNC_WRITE, µs.
    #[arg(long, default_value_t = 0)]
    pub compute_us: u64,
    /// Per-period computation times, µs, one per line: period k (the firmware's telemetry
    /// sequence k) takes line k, later periods `--compute-us`. For comparing with a chip whose
    /// compute time was measured period by period (hil-tests/tests/mcu.rs).
    #[arg(long, value_name = "FILE")]
    pub compute_trace: Option<std::path::PathBuf>,
    /// Pace the periods as the firmware's tick wait does on a chip: a period whose work ran
    /// past the next 10 ms tick starts the next one at once (a chip that does not keep its
    /// period). The compute times may then exceed 8000 µs (docs/firmware.md §10, round 14).
    #[arg(long)]
    pub chip_pacing: bool,
    /// Compute time by the firmware's phase at the period's start, µs: before the jump
    /// (stand-up, Ready), takeoff, flight, touchdown (standing included), after any
    /// `--compute-trace`.
    #[arg(long, value_name = "R,T,F,D", value_delimiter = ',')]
    pub compute_by_phase: Option<Vec<u64>>,
    /// With `--chip-pacing`: µs after each SYNC_WRITE before the next period may start (a
    /// chip's telemetry encoding and bookkeeping).
    #[arg(long, default_value_t = 0)]
    pub post_write_us: u64,
    /// Where each servo's 1 ms control tick falls after each millisecond of the master's
    /// clock, µs, six values in calibration order (default `servo::mounting::TICK_PHASE_S`).
    #[arg(long, value_name = "US,…", value_delimiter = ',')]
    pub tick_phases_us: Option<Vec<f64>>,
}

impl BusArgs {
    /// `--tick-phases-us` in seconds, or the default phases.
    pub fn tick_phases_s(&self) -> Result<[f64; 6]> {
        let Some(us) = &self.tick_phases_us else {
            return Ok(crate::servo::mounting::TICK_PHASE_S);
        };
        if us.len() != 6 || !us.iter().all(|v| (0.0..1000.0).contains(v)) {
            bail!("--tick-phases-us takes six values in [0, 1000) µs, got {us:?}");
        }
        Ok(core::array::from_fn(|k| us[k] * 1e-6))
    }
}

/// The per-period compute times of `--compute-trace`: one integer (µs, at most `limit_us`)
/// per non-empty line.
pub fn read_compute_trace(text: &str, limit_us: u64) -> Result<Vec<u64>> {
    let mut v = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let us: u64 = line
            .parse()
            .map_err(|_| anyhow::anyhow!("line {}: {line:?} is not a whole number of µs", i + 1))?;
        if us > limit_us {
            bail!("line {}: {us} µs is over {limit_us}", i + 1);
        }
        v.push(us);
    }
    if v.is_empty() {
        bail!("no compute times in the file");
    }
    Ok(v)
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum VoltageReadArg {
    Extended,
    RoundRobin,
}

impl BusArgs {
    pub fn hil_config(&self, duration_s: f64) -> Result<HilConfig> {
        if !(0.0..=1.0).contains(&self.byte_error_rate) {
            bail!(
                "--byte-error-rate must be in [0, 1], got {}",
                self.byte_error_rate
            );
        }
        if !(6.0..=24.0).contains(&self.supply_voltage) {
            bail!(
                "--supply-voltage must be in [6, 24] V, got {}",
                self.supply_voltage
            );
        }
        if !(0.0..=50.0).contains(&self.lag_ms) {
            bail!("--lag-ms must be in [0, 50], got {}", self.lag_ms);
        }
        // A fixed-paced period must hold its work (10 ms); a chip-paced one may run long, up
        // to the firmware's own limit on a period (1 s, beyond which its clock check faults).
        let limit_us = if self.chip_pacing { 1_000_000 } else { 8_000 };
        if self.compute_us > limit_us {
            bail!("--compute-us must be at most {limit_us} (8000 without --chip-pacing: the period is 10 ms)");
        }
        let compute_trace_us = match &self.compute_trace {
            None => Vec::new(),
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("--compute-trace {}", path.display()))?;
                read_compute_trace(&text, limit_us)
                    .with_context(|| format!("--compute-trace {}", path.display()))?
            }
        };
        let compute_by_phase_us = match self.compute_by_phase.as_deref() {
            None => None,
            Some(&[r, t, f, d]) if r.max(t).max(f).max(d) <= limit_us => Some([r, t, f, d]),
            Some(v) => bail!(
                "--compute-by-phase takes four values (Ready, takeoff, flight, touchdown) of at most {limit_us} µs, got {v:?}"
            ),
        };
        if self.post_write_us > 0 && !self.chip_pacing {
            bail!("--post-write-us needs --chip-pacing (a fixed-paced period starts on its tick)");
        }
        let mut c = HilConfig {
            duration_s,
            compute_us: self.compute_us,
            compute_trace_us,
            compute_by_phase_us,
            post_write_us: self.post_write_us,
            pacing: if self.chip_pacing {
                Pacing::Chip
            } else {
                Pacing::Fixed
            },
            tick_phase_s: self.tick_phases_s()?,
            faults: LinkFaults::byte_errors(self.byte_error_rate, self.seed),
            ..Default::default()
        };
        c.actuator.supply_v = self.supply_voltage;
        c.actuator.lag_s = self.lag_ms * 1e-3;
        c.actuator.ideal = self.ideal_actuators;
        if self.motor_interrupt {
            c.servo_timing.motor_interrupt = Some((1_000_000, 130_000));
        }
        c.bus.period.voltage = match self.voltage_read {
            VoltageReadArg::Extended => VoltageRead::Extended,
            VoltageReadArg::RoundRobin => VoltageRead::RoundRobin,
        };
        Ok(c)
    }
}

/// Prints the `bus` figures of a byte-level run.
pub fn print_bus_summary(b: &BusSummary, wall_s: f64, sim_s: f64) {
    crate::say!(
        "bus: {} periods, bus time mean {:.1} µs / max {:.1} µs vs wire minimum {:.1} µs ({:.3}×); \
         timeouts {}, checksum errors {}, retries {}; start-up {:.1} ms",
        b.periods,
        b.mean_bus_time_us,
        b.max_bus_time_us,
        b.wire_min_us,
        b.mean_bus_time_us / b.wire_min_us,
        b.timeouts,
        b.checksum_errors,
        b.retries,
        b.startup_ms
    );
    crate::say!(
        "wall time {:.3} s for {:.3} s simulated ({:.0}× real time)",
        wall_s,
        sim_s,
        sim_s / wall_s.max(1e-9)
    );
}

/// `brail serve` arguments.
#[derive(Args, Debug)]
pub struct ServeArgs {
    /// Create a pseudo-terminal and print its path (the first line on stdout).
    #[arg(long, conflicts_with = "device")]
    pub pty: bool,
    /// Serve on this serial port (e.g. a USB–RS485 adapter).
    #[arg(long)]
    pub device: Option<PathBuf>,
    /// Baud rate of --device, bit/s (the servos' Baud Rate register is set to match).
    #[arg(long, default_value_t = 1_000_000)]
    pub baud: u32,
    /// Freeze the robot at its initial posture instead of running the plant in real time.
    #[arg(long)]
    pub no_plant: bool,
    /// One servo straight from the factory (ID 1, Baud Rate 34) instead of the six
    /// commissioned ones: for the commissioning step (docs/bus.md).
    #[arg(long)]
    pub factory: bool,
    /// Record every byte served, both directions, to FILE when stopping (text format;
    /// `.bin`: binary; docs/capture.md), timed by the serve clock.
    #[arg(long)]
    pub capture: Option<PathBuf>,
    /// MCU-in-the-loop: run the servos and the plant in lockstep with the emulated time a
    /// chip emulator gives on standard input (`crate::lockstep`), not in wall time.
    #[arg(long, requires = "pty", conflicts_with_all = ["no_plant", "factory"])]
    pub lockstep: bool,
    /// --lockstep: the jump's end in scenario time, s (as `brail jump --duration`).
    #[arg(long, default_value_t = crate::jump::RunOptions::default().duration)]
    pub duration: f64,
    /// --lockstep: where summary.json and trace.csv of the jump go.
    #[arg(long, default_value = "out/mcu")]
    pub out: PathBuf,
}

/// Where the bytes come from.
enum Port {
    Pty { master: RawFd, _slave: RawFd },
    Serial(Box<dyn serialport::SerialPort>),
}

impl Port {
    /// Reads what is there within `timeout`; `Ok(None)` on hang-up / end of file.
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<Option<usize>> {
        match self {
            Port::Pty { master, .. } => {
                use nix::poll::{poll, PollFd, PollFlags};
                let mut fds = [PollFd::new(*master, PollFlags::POLLIN)];
                let ms = timeout.as_millis().clamp(0, 1000) as i32;
                match poll(&mut fds, ms) {
                    Ok(0) => return Ok(Some(0)),
                    Ok(_) => {}
                    Err(nix::errno::Errno::EINTR) => return Ok(Some(0)),
                    Err(e) => return Err(e).context("poll on the pty"),
                }
                match nix::unistd::read(*master, buf) {
                    Ok(0) => Ok(None),
                    Ok(n) => Ok(Some(n)),
                    Err(nix::errno::Errno::EINTR | nix::errno::Errno::EAGAIN) => Ok(Some(0)),
                    Err(nix::errno::Errno::EIO) => Ok(Some(0)),
                    Err(e) => Err(e).context("read from the pty"),
                }
            }
            Port::Serial(p) => {
                p.set_timeout(timeout.max(Duration::from_micros(100)))?;
                match p.read(buf) {
                    Ok(0) => Ok(None),
                    Ok(n) => Ok(Some(n)),
                    Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Ok(Some(0)),
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(Some(0)),
                    Err(e) => Err(e).context("read from the serial port"),
                }
            }
        }
    }

    fn write_all(&mut self, mut bytes: &[u8]) -> Result<()> {
        match self {
            Port::Pty { master, .. } => {
                while !bytes.is_empty() {
                    match nix::unistd::write(*master, bytes) {
                        Ok(n) => bytes = &bytes[n..],
                        Err(nix::errno::Errno::EINTR | nix::errno::Errno::EAGAIN) => {}
                        Err(e) => return Err(e).context("write to the pty"),
                    }
                }
                Ok(())
            }
            Port::Serial(p) => {
                p.write_all(bytes)?;
                p.flush()?;
                Ok(())
            }
        }
    }
}

impl Drop for Port {
    fn drop(&mut self) {
        if let Port::Pty { master, _slave } = self {
            let _ = nix::unistd::close(*master);
            let _ = nix::unistd::close(*_slave);
        }
    }
}

fn open_pty() -> Result<(Port, PathBuf)> {
    use nix::sys::termios::{cfmakeraw, tcgetattr, tcsetattr, SetArg};
    let pty = nix::pty::openpty(None, None).context("openpty")?;
    let mut t = tcgetattr(pty.slave).context("tcgetattr on the pty")?;
    cfmakeraw(&mut t);
    tcsetattr(pty.slave, SetArg::TCSANOW, &t).context("tcsetattr on the pty")?;
    let path = nix::unistd::ttyname(pty.slave).context("ttyname of the pty")?;
    // The slave stays open here, so clients may open and close it any number of times.
    Ok((
        Port::Pty {
            master: pty.master,
            _slave: pty.slave,
        },
        path,
    ))
}

/// Stops on SIGINT / SIGTERM, and (with `watch_stdin`) on end of file of standard input when
/// that is a pipe.
fn stop_flag(watch_stdin: bool) -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGINT, stop.clone())?;
    signal_hook::flag::register(signal_hook::consts::SIGTERM, stop.clone())?;
    let is_pipe = std::fs::metadata("/proc/self/fd/0")
        .map(|m| {
            use std::os::unix::fs::FileTypeExt;
            m.file_type().is_fifo()
        })
        .unwrap_or(false);
    if is_pipe && watch_stdin {
        let s = stop.clone();
        std::thread::spawn(move || {
            let mut sink = [0u8; 256];
            let mut stdin = std::io::stdin();
            while let Ok(n) = stdin.read(&mut sink) {
                if n == 0 {
                    break;
                }
            }
            s.store(true, Ordering::SeqCst);
        });
    }
    Ok(stop)
}

pub fn serve_cmd(a: ServeArgs) -> Result<()> {
    if !a.pty && a.device.is_none() {
        bail!("say where to serve: --pty or --device PATH");
    }
    let choice = units::baud_register_for(a.baud)
        .with_context(|| format!("--baud must be positive, got {}", a.baud))?;
    if choice.error.abs() > 0.03 {
        bail!(
            "--baud {} is not a Dynamixel rate (nearest: register {} = {:.0} bit/s, {:+.1} %)",
            a.baud,
            choice.register,
            choice.actual_bps,
            choice.error * 100.0
        );
    }
    if let Some(path) = &a.capture {
        // Fail now, not after a session, if the file cannot be written.
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    }
    let mut capture = a.capture.as_ref().map(|_| Capture::default());
    let stop = stop_flag(!a.lockstep)?;
    let (mut port, label) = if a.pty {
        let (port, path) = open_pty()?;
        crate::say!("{}", path.display());
        std::io::stdout().flush()?;
        (port, format!("pty {}", path.display()))
    } else {
        let path = a.device.clone().unwrap_or_default();
        let p = serialport::new(path.to_string_lossy(), a.baud)
            .timeout(Duration::from_millis(1))
            .open()
            .with_context(|| format!("cannot open {}", path.display()))?;
        (
            Port::Serial(p),
            format!("{} at {} bit/s", path.display(), a.baud),
        )
    };
    if a.lockstep {
        return serve_lockstep(&mut port, &label, &a);
    }
    let mut servos: Vec<Servo> = if a.factory {
        vec![Servo::factory(ActuatorParams::default())]
    } else {
        crate::hil::commissioned_servos(&HilConfig {
            baud_register: choice.register,
            ..Default::default()
        })
    };
    let model = Model::new(&Params::<f64>::table_i());
    let scenario =
        crate::scenario::Scenario::build(crate::scenario::ScenarioName::Default, &model)?;
    let mut plant = Plant::from_state(model, PlantConfig::default(), scenario.initial);
    let physics_servos = |servos: &mut [Servo], plant: &mut Plant, dt: f64, run: bool| {
        let s = *plant.state();
        let mut u = [0.0; 3];
        for (servo, m) in servos.iter_mut().zip(MOUNTING.iter()) {
            let j = m.joint as usize;
            let tau = servo.update(
                m.servo_angle(s.theta[j + 1]),
                m.servo_rate(s.theta_dot[j + 1]),
                dt,
            );
            u[j] += m.joint_torque(tau);
        }
        if run && !plant.stopped() {
            plant.step(u);
        }
    };
    physics_servos(&mut servos, &mut plant, 0.0, false);
    eprintln!(
        "brail serve: {} emulated RX-64 on {label}{}; stop with Ctrl-C",
        servos.len(),
        if a.no_plant {
            ", robot frozen"
        } else {
            ", plant in real time"
        }
    );
    let t0 = Instant::now();
    let dt = plant.config.dt;
    let mut steps_done: u64 = 0;
    let mut buf = [0u8; 512];
    let rate_ok = |s: &Servo| {
        a.pty
            || (units::baud_rate_exact(s.baud_register()) as f64 / a.baud as f64 - 1.0).abs() < 0.03
    };
    let mut serve = || -> Result<()> {
        while !stop.load(Ordering::SeqCst) {
            let n = match port.read(&mut buf, Duration::from_millis(1))? {
                None => {
                    eprintln!("brail serve: {label} closed");
                    break;
                }
                Some(n) => n,
            };
            let now_ns = t0.elapsed().as_nanos() as u64;
            record(&mut capture, now_ns, Direction::Tx, &buf[..n]);
            for &b in &buf[..n] {
                for s in servos.iter_mut() {
                    if !rate_ok(s) {
                        continue;
                    }
                    if let Some(r) = s.receive(b, now_ns) {
                        if r.delay_ns > 50_000 {
                            std::thread::sleep(Duration::from_nanos(r.delay_ns));
                        }
                        port.write_all(&r.bytes)?;
                        let sent = t0.elapsed().as_nanos() as u64;
                        record(&mut capture, sent, Direction::Rx, &r.bytes);
                    }
                }
            }
            // Physics in real time (at most 0.1 s of catch-up per turn).
            let due = (t0.elapsed().as_secs_f64() / dt) as u64;
            let mut k = 0;
            while steps_done < due && k < 1000 {
                physics_servos(&mut servos, &mut plant, dt, !a.no_plant);
                steps_done += 1;
                k += 1;
            }
            steps_done = steps_done.max(due.saturating_sub(1000));
        }
        Ok(())
    };
    let served = serve();
    eprintln!("brail serve: stopped");
    // What was served up to a failure is kept too.
    if let (Some(path), Some(cap)) = (&a.capture, &capture) {
        // Standard output is the pty path's (and may be closed by now).
        eprintln!(
            "{}",
            crate::capture::save(path, cap, &format!("brail serve on {label}"))?
        );
    }
    served
}

/// Appends served bytes to the capture, if one is kept.
fn record(capture: &mut Option<Capture>, t_ns: u64, direction: Direction, bytes: &[u8]) {
    if let (Some(c), false) = (capture.as_mut(), bytes.is_empty()) {
        c.push(t_ns as f64 * 1e-9, direction, bytes, RUN_GAP_S);
    }
}

/// `--lockstep`: one bus turn per `burst` line on standard input (`crate::lockstep`), until
/// the jump is over or the input ends; then the jump's summary.
fn serve_lockstep(port: &mut Port, label: &str, a: &ServeArgs) -> Result<()> {
    use crate::lockstep::{parse_burst, reply_line, Lockstep, Turn};
    use std::io::BufRead;
    if !(a.duration > 0.0 && a.duration <= 600.0) {
        bail!("--duration must be in (0, 600] s, got {}", a.duration);
    }
    let mut world = Lockstep::new(a.duration)?;
    let model = *world.model();
    eprintln!("brail serve: 6 emulated RX-64 on {label}, in lockstep with standard input");
    let mut stdout = std::io::stdout().lock();
    for line in std::io::stdin().lock().lines() {
        let line = line.context("reading standard input")?;
        if line.trim().is_empty() {
            continue;
        }
        let (de_low, times) = parse_burst(&line)?;
        let bytes = read_exactly(port, times.len())?;
        let burst: Vec<(u64, u8)> = times.into_iter().zip(bytes).collect();
        match world.turn(&burst, de_low)? {
            Turn::Reply(reply) => {
                let data: Vec<u8> = reply.iter().map(|&(_, b)| b).collect();
                port.write_all(&data)?;
                writeln!(stdout, "{}", reply_line(&reply))?;
            }
            Turn::End => {
                writeln!(stdout, "end")?;
                stdout.flush()?;
                break;
            }
        }
        stdout.flush()?;
    }
    let result = world.finish()?;
    crate::report::write(&a.out, &result, &model, false)?;
    let s = &result.summary;
    eprintln!(
        "brail serve: {}; max height {:.4} m, flight {:.4} s; wrote {}",
        s.outcome,
        s.max_height_m,
        s.flight_time_s.unwrap_or(0.0),
        a.out.display()
    );
    Ok(())
}

/// Reads `n` bytes from `port` (the chip's burst, written before its `burst` line).
fn read_exactly(port: &mut Port, n: usize) -> Result<Vec<u8>> {
    let mut out = vec![0u8; n];
    let mut got = 0;
    let give_up = Instant::now() + Duration::from_secs(10);
    while got < n {
        match port.read(&mut out[got..], Duration::from_millis(100))? {
            None => bail!("the pty closed in the middle of a burst"),
            Some(k) => got += k,
        }
        if got < n && Instant::now() > give_up {
            bail!("a burst of {n} bytes announced, {got} arrived on the pty within 10 s");
        }
    }
    Ok(out)
}

#[cfg(test)]
mod compute_trace_tests {
    use super::read_compute_trace;

    #[test]
    fn a_compute_trace_is_one_value_per_line() {
        assert_eq!(
            read_compute_trace("68\n\n305\n 70 \n", 8_000).unwrap(),
            vec![68, 305, 70]
        );
    }

    #[test]
    fn a_bad_compute_trace_names_the_line() {
        let e = read_compute_trace("68\n3.5\n", 8_000)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2"), "{e}");
        let e = read_compute_trace("68\n9000\n", 8_000)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("8000"), "{e}");
        assert_eq!(read_compute_trace("9000\n", 20_000).unwrap(), vec![9000]);
        assert!(read_compute_trace("\n \n", 8_000).is_err());
    }
}
