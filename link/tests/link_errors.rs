//! The errors a user of `link` meets, each against a fake board: the far side of a pseudo-terminal pair that the
//! test drives itself (no emulator). No such port, not a serial port, port busy, board not answering, protocol
//! version mismatch, and garbage (a wrong baud rate looks like this: byte strings that fail the CRC).

use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::OwnedFd;
use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::Duration;

use controller_core::protocol::{encode_status_reply, StatusReply, FRAME_MAX, PROTOCOL_VERSION};

/// A pseudo-terminal pair: the board's end (`master`, the test writes and reads it) and the port's path.
fn fake_board() -> (File, PathBuf) {
    use rustix::pty::{grantpt, openpt, ptsname, unlockpt, OpenptFlags};
    let master: OwnedFd = openpt(OpenptFlags::RDWR | OpenptFlags::NOCTTY).expect("openpt");
    grantpt(&master).expect("grantpt");
    unlockpt(&master).expect("unlockpt");
    let name = ptsname(&master, Vec::new()).expect("ptsname");
    (File::from(master), PathBuf::from(name.to_str().expect("utf-8 pty name")))
}

fn link(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_link")).args(args).output().expect("run link")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `link --port PORT status` while `board` answers each query with `answer` (the query is read first).
fn status_against(answer: impl FnOnce(&mut File) + Send + 'static) -> Output {
    let (mut master, port) = fake_board();
    let t = std::thread::spawn(move || {
        let mut buf = [0u8; 256];
        // the tool's first query (the terminal is raw once the tool has opened it)
        let _ = master.read(&mut buf);
        answer(&mut master);
        std::thread::sleep(Duration::from_secs(4));
    });
    let out = link(&["--port", port.to_str().unwrap(), "status"]);
    drop(t);
    out
}

#[test]
fn no_such_port_and_not_a_serial_port() {
    let o = link(&["--port", "/dev/does-not-exist", "status"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no such port: /dev/does-not-exist"), "{}", stderr(&o));
    let o = link(&["--port", "Cargo.toml", "status"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("Cargo.toml is not a serial port"), "{}", stderr(&o));
}

#[test]
fn bad_durations_and_rates_are_refused_by_name_before_the_port_is_opened() {
    // the port does not exist: a refusal that names the flag came before any attempt to open it
    for (args, flag) in [
        (&["watch", "--seconds", "-1"][..], "`--seconds`"),
        (&["watch", "--seconds", "nan"], "`--seconds`"),
        (&["watch", "--seconds", "1e300"], "`--seconds`"),
        (&["watch", "--seconds", "0"], "`--seconds`"),
        (&["watch", "--hz", "-inf"], "`--hz`"),
        (&["watch", "--hz", "0"], "`--hz`"),
        (&["record", "--seconds", "-1e-300", "--out", "x.csv"], "`--seconds`"),
        (&["record", "--seconds", "inf", "--out", "x.csv"], "`--seconds`"),
    ] {
        let o = link(&[&["--port", "/dev/does-not-exist"][..], args].concat());
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(e.contains(flag) && !e.contains("no such port"), "{args:?}: {e}");
    }
}

#[test]
fn a_port_in_use_is_busy() {
    let (_master, port) = fake_board();
    let held = link::Port::open(&port, 921_600).expect("first open");
    let o = link(&["--port", port.to_str().unwrap(), "status"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains(&format!("port busy: {} is in use", port.display())), "{}", stderr(&o));
    drop(held);
}

#[test]
fn a_silent_board_times_out_naming_the_port() {
    let (_master, port) = fake_board();
    let t0 = std::time::Instant::now();
    let o = link(&["--port", port.to_str().unwrap(), "status"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains(&format!("board not answering on {}", port.display())), "{e}");
    assert!(e.contains("status query"), "{e}");
    assert!(t0.elapsed() < Duration::from_secs(10));
}

#[test]
fn another_protocol_version_names_both_versions() {
    let o = status_against(|m| {
        // a status reply of the next protocol version, with a valid CRC
        let _ = m.write_all(&frame_of_version(PROTOCOL_VERSION.wrapping_add(1)));
    });
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("protocol version mismatch on /dev/pts/"), "{e}");
    assert!(
        e.contains(&format!(
            "board speaks version {}, this tool version {PROTOCOL_VERSION}",
            PROTOCOL_VERSION.wrapping_add(1)
        )),
        "{e}"
    );
}

#[test]
fn garbage_is_reported_as_crc_failures() {
    let o = status_against(|m| {
        // a good status reply with one byte changed per copy, as bytes at a wrong baud rate arrive
        let mut buf = [0u8; FRAME_MAX];
        let n = encode_status_reply(&StatusReply { ack_seq: 1, ..Default::default() }, &mut buf).unwrap();
        for k in 0..5 {
            let mut f = buf[..n].to_vec();
            f[3 + k] ^= 0x5a;
            if f[..n - 1].contains(&0) {
                f[3 + k] ^= 0x5a ^ 0x11;
            }
            let _ = m.write_all(&f);
        }
    });
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("garbage on /dev/pts/"), "{e}");
    assert!(e.contains("failed the CRC check"), "{e}");
    assert!(e.contains("wrong baud rate?"), "{e}");
}

/// A status reply framed as `version` would (postcard, CRC-32, COBS, terminator).
fn frame_of_version(version: u8) -> Vec<u8> {
    // the frame of this version, re-headed: decode the COBS, change the version byte, fix the CRC, re-encode
    let mut buf = [0u8; FRAME_MAX];
    let n = encode_status_reply(&StatusReply { ack_seq: 1, ..Default::default() }, &mut buf).unwrap();
    let mut raw = cobs_decode(&buf[..n - 1]);
    raw[0] = version;
    let body = raw.len() - 4;
    let crc = crc32(&raw[..body]);
    raw[body..].copy_from_slice(&crc.to_le_bytes());
    let mut out = cobs_encode(&raw);
    out.push(0);
    out
}

fn crc32(data: &[u8]) -> u32 {
    // ISO-HDLC CRC-32 (the protocol's)
    let mut crc = 0xffff_ffffu32;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xedb8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

fn cobs_decode(enc: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < enc.len() {
        let code = enc[i] as usize;
        out.extend_from_slice(&enc[i + 1..i + code]);
        i += code;
        if code < 0xff && i < enc.len() {
            out.push(0);
        }
    }
    out
}

fn cobs_encode(raw: &[u8]) -> Vec<u8> {
    let mut out = vec![0u8];
    let mut code_at = 0;
    let mut code = 1u8;
    for &b in raw {
        if b == 0 {
            out[code_at] = code;
            code_at = out.len();
            out.push(0);
            code = 1;
        } else {
            out.push(b);
            code += 1;
            if code == 0xff {
                out[code_at] = code;
                code_at = out.len();
                out.push(0);
                code = 1;
            }
        }
    }
    out[code_at] = code;
    out
}
