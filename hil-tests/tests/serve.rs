//! `brail serve` as a process: the pty path first on stdout, bad arguments refused, SIGTERM
//! and SIGINT stop it cleanly, bytes on the pty are answered.

use std::io::{BufRead, BufReader, Read, Write};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn brail() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap().to_path_buf();
    // Built every time (a no-op when fresh): `cargo test -p brail-hil-tests` does not
    // rebuild another package's binary, and a stale one would test old code.
    static BUILT: std::sync::Once = std::sync::Once::new();
    BUILT.call_once(|| {
        let mut c = Command::new(env!("CARGO"));
        c.args(["build", "-p", "brail-host-sim", "--bin", "brail"]);
        if dir.ends_with("release") {
            c.arg("--release");
        }
        assert!(c.status().unwrap().success());
    });
    dir.join("brail")
}

#[test]
fn bad_arguments_give_a_message_and_a_non_zero_exit() {
    for args in [
        vec!["serve"],
        vec!["serve", "--pty", "--baud", "3000000"],
        vec!["serve", "--device", "/nonexistent/ttyUSB9"],
        vec!["serve", "--pty", "--device", "/dev/null"],
        vec!["serve", "--lockstep"],
        vec!["serve", "--pty", "--lockstep", "--no-plant"],
    ] {
        let out = Command::new(brail())
            .args(&args)
            .stdin(Stdio::null())
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.len() > 10, "{args:?}: {err}");
    }
}

fn wait_exit(child: &mut std::process::Child) -> std::process::ExitStatus {
    let t0 = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return st;
        }
        assert!(t0.elapsed() < Duration::from_secs(5), "did not stop");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `brail serve --pty --no-plant` with `extra` arguments, and its pty opened (the path is the
/// first line it prints).
fn serve_on_a_pty(extra: &[&std::ffi::OsStr]) -> (std::process::Child, std::fs::File) {
    let mut child = Command::new(brail())
        .args(["serve", "--pty", "--no-plant"])
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let tty = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(line.trim())
        .unwrap();
    (child, tty)
}

#[test]
fn answers_a_ping_on_the_pty_and_stops_on_sigterm_and_sigint() {
    for sig in ["-TERM", "-INT"] {
        let (mut child, mut tty) = serve_on_a_pty(&[]);
        // Raw enough for bytes: the server set the pty raw; no echo, no translation.
        tty.write_all(&[0xFF, 0xFF, 0x03, 0x02, 0x01, 0xF9])
            .unwrap();
        let mut got = [0u8; 6];
        tty.read_exact(&mut got).unwrap();
        assert_eq!(got, [0xFF, 0xFF, 0x03, 0x02, 0x00, 0xFA]);
        let st = Command::new("kill")
            .args([sig, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(st.success());
        let st = wait_exit(&mut child);
        assert!(st.success(), "{sig}: {st}");
    }
}

/// `--capture FILE`: what went over the pty, both ways, is in FILE when the server stops,
/// timed by its clock; the served exchange decodes and pairs as a ping and its status.
#[test]
fn records_the_served_bytes_with_capture() {
    use brail_host_sim::capture::{frames, text, Direction};
    let file = std::env::temp_dir().join(format!("brail-serve-{}.cap", std::process::id()));
    let (mut child, mut tty) = serve_on_a_pty(&["--capture".as_ref(), file.as_os_str()]);
    let ping = [0xFF, 0xFF, 0x03, 0x02, 0x01, 0xF9];
    let status = [0xFF, 0xFF, 0x03, 0x02, 0x00, 0xFA];
    let mut got = [0u8; 6];
    for _ in 0..2 {
        tty.write_all(&ping).unwrap();
        tty.read_exact(&mut got).unwrap();
        assert_eq!(got, status);
    }
    let st = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    assert!(wait_exit(&mut child).success());
    let cap = text::read(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let _ = std::fs::remove_file(&file);
    let bytes = |d: Direction| -> Vec<u8> {
        cap.runs
            .iter()
            .filter(|r| r.direction == d)
            .flat_map(|r| r.bytes.clone())
            .collect()
    };
    assert_eq!(bytes(Direction::Tx), [ping, ping].concat());
    assert_eq!(bytes(Direction::Rx), [status, status].concat());
    assert!(cap.runs.windows(2).all(|w| w[0].t <= w[1].t));
    let d = frames::decode(&cap);
    assert_eq!(d.packets.len(), 4);
    assert!(d.issues.is_empty(), "{:?}", d.issues);
    assert!(d.exchanges.iter().all(|e| e.reply.is_some()));
}
