//! Running the firmware under `qemu-system-arm` and parsing what it prints.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How long one firmware run may take (it takes well under a second).
pub const TIMEOUT: Duration = Duration::from_secs(120);

/// Runs `elf` on QEMU's `mps2-an386` (Cortex-M4) with semihosting and `-icount shift=0`
/// (one virtual nanosecond per instruction: deterministic, and what makes SysTick count
/// instructions). Returns stdout; panics on a non-zero exit or a timeout.
pub fn run(qemu: &Path, elf: &Path) -> String {
    let mut child = Command::new(qemu)
        .args([
            "-machine",
            "mps2-an386",
            "-cpu",
            "cortex-m4",
            "-semihosting-config",
            "enable=on,target=native",
            "-nographic",
            "-monitor",
            "none",
            "-serial",
            "none",
            "-icount",
            "shift=0",
            "-kernel",
        ])
        .arg(elf)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("qemu-system-arm starts");
    let mut stdout = child.stdout.take().expect("piped stdout");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stdout.read_to_string(&mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("qemu can be waited for") {
            break status;
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("qemu did not finish within {TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let out = reader.join().expect("reader thread");
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut err);
    }
    assert!(
        status.success(),
        "firmware exited with {status}\nstdout:\n{out}\nstderr:\n{err}"
    );
    out
}

/// Calls and SysTick ticks of one measured function.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Cost {
    pub calls: u64,
    pub ticks: u64,
}

/// The firmware's report (see `firmware-target/src/main.rs` for the line format).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Output {
    pub calib_nops: u64,
    pub calib_ticks: u64,
    pub overhead_segments: u64,
    pub overhead_ticks: u64,
    pub steps: u64,
    pub mag_steps: u64,
    pub gps_steps: u64,
    pub accepted: u64,
    /// Non-finite, non-positive variance, gate, disabled, out of range.
    pub rejected: [u64; 5],
    pub x: Vec<f32>,
    pub pdiag: Vec<f32>,
    pub cost: BTreeMap<String, Cost>,
    /// Steps, total ticks, largest step.
    pub imu: (u64, u64, u64),
    pub mag: (u64, u64, u64),
    pub gps: (u64, u64, u64),
    pub filter_bytes: u64,
    /// The C filter's build (feature `c-filter`): the C compiler's `-O` flag and
    /// `sizeof(tracking_filter)`.
    pub c_filter: Option<(String, u64)>,
}

impl Output {
    /// Parses the firmware's lines; panics on anything malformed or missing.
    pub fn parse(text: &str) -> Output {
        let mut o = Output::default();
        let mut done = false;
        let mut x = BTreeMap::new();
        let mut p = BTreeMap::new();
        for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
            let f: Vec<&str> = line.split_whitespace().collect();
            let num = |i: usize| -> u64 {
                f.get(i)
                    .and_then(|s| s.parse().ok())
                    .unwrap_or_else(|| panic!("field {i} of `{line}` is not a number"))
            };
            let bits = |i: usize| -> f32 {
                f.get(i)
                    .and_then(|s| u32::from_str_radix(s, 16).ok())
                    .map(f32::from_bits)
                    .unwrap_or_else(|| panic!("field {i} of `{line}` is not hex bits"))
            };
            match f.first().copied() {
                Some("calib") => (o.calib_nops, o.calib_ticks) = (num(1), num(2)),
                Some("overhead") => (o.overhead_segments, o.overhead_ticks) = (num(1), num(2)),
                Some("steps") => o.steps = num(1),
                Some("mag_steps") => o.mag_steps = num(1),
                Some("gps_steps") => o.gps_steps = num(1),
                Some("accepted") => o.accepted = num(1),
                Some("rejected") => o.rejected = [num(1), num(2), num(3), num(4), num(5)],
                Some("x") => {
                    x.insert(num(1), bits(2));
                }
                Some("pdiag") => {
                    p.insert(num(1), bits(2));
                }
                Some("cost") => {
                    let name = f.get(1).expect("cost has a name").to_string();
                    o.cost.insert(
                        name,
                        Cost {
                            calls: num(2),
                            ticks: num(3),
                        },
                    );
                }
                Some("imu") => o.imu = (num(1), num(2), num(3)),
                Some("mag") => o.mag = (num(1), num(2), num(3)),
                Some("gps") => o.gps = (num(1), num(2), num(3)),
                Some("filter_bytes") => o.filter_bytes = num(1),
                Some("c_filter") => {
                    let opt = f
                        .get(1)
                        .expect("c_filter has the C optimisation")
                        .to_string();
                    o.c_filter = Some((opt, num(2)));
                }
                Some("done") => done = true,
                _ => panic!("unexpected firmware line `{line}`"),
            }
        }
        assert!(done, "the firmware did not finish:\n{text}");
        let dense = |m: BTreeMap<u64, f32>, what: &str| -> Vec<f32> {
            let v: Vec<f32> = m.values().copied().collect();
            let keys: Vec<u64> = m.keys().copied().collect();
            let expected: Vec<u64> = (0..v.len() as u64).collect();
            assert_eq!(keys, expected, "{what} indices");
            v
        };
        o.x = dense(x, "x");
        o.pdiag = dense(p, "pdiag");
        o
    }

    /// Executed instructions per SysTick tick, from the `nop` calibration: 40 when QEMU
    /// runs with `-icount shift=0` (1 ns per instruction) and SysTick on the 25 MHz core
    /// clock. The calibration loop adds a few instructions per 1000 `nop`s, so the ratio
    /// is taken to the nearest integer, and must be close to it.
    pub fn instructions_per_tick(&self) -> u64 {
        assert!(self.calib_ticks > 0, "SysTick did not run");
        let ratio = self.calib_nops as f64 / self.calib_ticks as f64;
        let k = ratio.round();
        assert!(
            (ratio - k).abs() / k < 0.01,
            "nops per tick {ratio} is not near an integer: is QEMU running with -icount?"
        );
        k as u64
    }

    /// Mean executed instructions per call of `function`.
    pub fn instructions_per_call(&self, function: &str) -> Option<f64> {
        let c = self.cost.get(function)?;
        (c.calls > 0).then(|| (c.ticks * self.instructions_per_tick()) as f64 / c.calls as f64)
    }

    /// Mean executed instructions of the IMU part of a step (predict + 3 gyro + 3 accel).
    pub fn imu_instructions(&self) -> f64 {
        (self.imu.1 * self.instructions_per_tick()) as f64 / self.imu.0.max(1) as f64
    }

    /// Mean executed instructions of the three magnetometer rows.
    pub fn mag_instructions(&self) -> f64 {
        (self.mag.1 * self.instructions_per_tick()) as f64 / self.mag.0.max(1) as f64
    }
}
