//! Ingest benchmark (numbers, not assertions), on two recordings, each written three ways (a
//! zstd MCAP, an lz4 ROS1 bag and a rosbag2 `.db3`):
//!
//! - `session` (`recording/session.rs`): a tactile session as users record it, many small
//!   messages (XELA, F/T, poses, a 7-joint `JointState`, episode markers), laid out as rosbag2 and
//!   `rosbag record` lay theirs out; `TAXEL_BENCH_MINUTES` long (120: 2.52 M messages).
//! - `synthetic` (`recording/mod.rs`): ≥ `TAXEL_BENCH_MB` (520) of a XELA-like stream, F/T and
//!   poses, the MCAP in ROS1 encoding.
//!
//! Each file is ingested to Parquet with 1 and 2 worker threads, each in a fresh process of its
//! own (this binary again) so that its peak memory is its own, in turn for `TAXEL_BENCH_ROUNDS`
//! rounds (3; the best of each is shown, with the range and the round-by-round scaling); reading
//! and decompressing alone is timed to show the bound, and two one-worker ingests at once (in
//! processes of their own, started together, timed until the later is done) show what the
//! machine's second core gives independent work (a VM's two cores may share one physical core):
//! what `--jobs 2` is measured against.
//!
//!   cargo bench -p taxel-ingest --bench ingest
//!   TAXEL_BENCH_RECORDINGS=session TAXEL_BENCH_MINUTES=30 TAXEL_BENCH_FORMATS=mcap,bag,db3 \
//!     cargo bench -p taxel-ingest --bench ingest
//!
//! With `TAXEL_BENCH_KEEP=1` the recordings stay in `TAXEL_BENCH_DIR` and are reused, so that a
//! profiler (or `taxel ingest`) can be pointed at the same file.

mod recording;

use std::path::Path;
use std::time::Instant;

use recording::{generate, generate_bag, generate_db3, kb, session};
use taxel_ingest::container::Event;
use taxel_ingest::ingest::{detect, ingest, Format, IngestOptions};
use taxel_ingest::mcap::McapEvents;
use taxel_ingest::msglib::MsgLibrary;
use taxel_ingest::rosbag1::BagEvents;
use taxel_ingest::rosbag2::{self, Db3Events};

/// Set in the child processes that run one ingest: `JOBS READ_RATE FILE`.
const CHILD: &str = "TAXEL_BENCH_INGEST";

/// Set, beside `CHILD`, in the two children of a pair (see [`pair_rate`]).
const PAIRED: &str = "TAXEL_BENCH_PAIRED";

fn main() {
    keep_freed_memory();
    if let Ok(args) = std::env::var(CHILD) {
        let mut a = args.splitn(3, ' ');
        let (jobs, read_rate, file) = (
            a.next().unwrap().parse().unwrap(),
            a.next().unwrap().parse().unwrap(),
            Path::new(a.next().unwrap()),
        );
        if std::env::var_os(PAIRED).is_some() {
            paired_ingest(file, jobs);
            return;
        }
        let mb_file = std::fs::metadata(file).unwrap().len() as f64 / 1e6;
        let rate = ingest_once(file, jobs, mb_file, read_rate);
        println!("RATE {rate}");
        return;
    }
    let mb: u64 = std::env::var("TAXEL_BENCH_MB").ok().and_then(|v| v.parse().ok()).unwrap_or(520);
    let minutes: u64 =
        std::env::var("TAXEL_BENCH_MINUTES").ok().and_then(|v| v.parse().ok()).unwrap_or(120);
    let base = std::env::var("TAXEL_BENCH_DIR")
        .unwrap_or_else(|_| std::env::temp_dir().display().to_string());
    let recordings =
        std::env::var("TAXEL_BENCH_RECORDINGS").unwrap_or_else(|_| "session,synthetic".into());
    let formats = std::env::var("TAXEL_BENCH_FORMATS").unwrap_or_else(|_| "mcap,bag,db3".into());
    let keep = std::env::var_os("TAXEL_BENCH_KEEP").is_some();
    let dir = tempfile::tempdir_in(&base).unwrap();
    let seconds = minutes * 60;
    for recording in recordings.split(',') {
        let size = match recording {
            "session" => format!("{minutes}min"),
            "synthetic" => format!("{mb}MB"),
            other => panic!("unknown recording {other}: session or synthetic"),
        };
        for format in formats.split(',') {
            let file = if keep {
                Path::new(&base).join(format!("taxel-bench-{recording}-{size}.{format}"))
            } else {
                dir.path().join(format!("bench-{recording}.{format}"))
            };
            let t = Instant::now();
            match (recording, format) {
                _ if keep && file.exists() => {}
                ("session", "mcap") => _ = session::write_mcap(&file, seconds),
                ("session", "bag") => _ = session::write_bag(&file, seconds),
                ("session", "db3") => _ = session::write_db3(&file, seconds),
                (_, "mcap") => _ = generate(&file, mb << 20),
                (_, "bag") => generate_bag(&file, mb << 20),
                (_, "db3") => generate_db3(&file, mb << 20),
                (_, other) => panic!("unknown format {other}: mcap, bag or db3"),
            }
            let mb_file = std::fs::metadata(&file).unwrap().len() as f64 / 1e6;
            println!(
                "\n{recording} {format}: generated {mb_file:.0} MB in {:.1} s",
                t.elapsed().as_secs_f64()
            );
            let read_rate = read_only(&file, mb_file);
            run_ingest(&file, read_rate);
            if !keep {
                std::fs::remove_file(&file).unwrap();
            }
        }
    }
}

/// Reading the container and expanding every unit (decompressing chunks, splitting records,
/// selecting rows) on one thread, without decoding a message: the floor under the ingest. MB/s of
/// recording, the best of three reads after one that warms the page cache.
fn read_only(file: &Path, mb_file: f64) -> f64 {
    let scratch = tempfile::tempdir().unwrap();
    let read = || match detect(file).unwrap() {
        Format::Mcap => expand_all(McapEvents::open(file).unwrap()),
        Format::Rosbag1 => expand_all(BagEvents::open(file, false).unwrap()),
        Format::Rosbag2 => {
            let bag = rosbag2::open(file).unwrap();
            let library = MsgLibrary::open(None).unwrap();
            expand_all(Db3Events::open(file, &bag, &library, false, scratch.path()).unwrap().0)
        }
    };
    read();
    let (secs, expanded) = best_of(3, read);
    println!(
        "read and decompress only, 1 thread: {:.0} MB/s of recording ({:.0} MB/s expanded)",
        mb_file / secs,
        expanded as f64 / 1e6 / secs
    );
    mb_file / secs
}

/// glibc's thresholds as the CLI sets them (`taxel_torch::keep_freed_memory`, which this crate
/// cannot reach): freed batch buffers of up to 32 MiB stay in the heap instead of coming back as
/// fresh pages, faulted and zeroed anew.
fn keep_freed_memory() {
    // SAFETY: mallopt only changes allocator tunables.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 512 << 20);
    }
}

/// CPU seconds (user and system) this process has used, all its threads together.
fn cpu_seconds() -> f64 {
    // SAFETY: getrusage fills the struct it is given.
    let usage = unsafe {
        let mut usage: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut usage);
        usage
    };
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    secs(usage.ru_utime) + secs(usage.ru_stime)
}

/// The shortest of `n` runs (this machine's neighbours make single runs vary) and its result.
fn best_of<T>(n: usize, mut run: impl FnMut() -> T) -> (f64, T) {
    fastest(n, || {
        let t = Instant::now();
        let out = run();
        (t.elapsed().as_secs_f64(), out)
    })
}

/// The run of `n` whose own timing (the seconds it returns) is shortest, and its result.
fn fastest<T>(n: usize, mut run: impl FnMut() -> (f64, T)) -> (f64, T) {
    (0..n).map(|_| run()).min_by(|a, b| a.0.total_cmp(&b.0)).expect("n > 0")
}

fn expand_all(events: impl Iterator<Item = Result<Event, taxel_ingest::Error>>) -> u64 {
    let mut bytes = 0;
    for event in events {
        if let Event::Unit { expand, .. } = event.unwrap() {
            let expanded = expand().unwrap();
            assert!(expanded.lost.is_empty(), "{:?}", expanded.lost);
            bytes += expanded.buffer.len() as u64;
        }
    }
    bytes
}

fn run_ingest(file: &Path, read_rate: f64) {
    let start = |jobs: usize| {
        let mut child = std::process::Command::new(std::env::current_exe().unwrap());
        child.env(CHILD, format!("{jobs} {read_rate} {}", file.display()));
        child
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    // The child's rate and the lines it printed.
    let finish = |child: std::process::Child| -> (f64, Vec<String>) {
        let out = child.wait_with_output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "an ingest failed: {text}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let rate = text
            .lines()
            .find_map(|l| l.strip_prefix("RATE "))
            .expect("the child prints its rate")
            .parse()
            .unwrap();
        (rate, text.lines().filter(|l| !l.starts_with("RATE ")).map(str::to_owned).collect())
    };
    // `--jobs 1` and `--jobs 2` in turn, a few rounds: the machine's neighbours change its speed
    // from one minute to the next (measured: docs/benchmarks.md), which two configurations
    // measured one after the other would take for a difference between them.
    let rounds: usize =
        std::env::var("TAXEL_BENCH_ROUNDS").ok().and_then(|v| v.parse().ok()).unwrap_or(3).max(1);
    let mut runs: [Vec<(f64, Vec<String>)>; 2] = [Vec::new(), Vec::new()];
    for _ in 0..rounds {
        for (k, jobs) in [1, 2].into_iter().enumerate() {
            runs[k].push(finish(start(jobs)));
        }
    }
    let mut rates = Vec::new();
    for (k, jobs) in [1, 2].into_iter().enumerate() {
        let best = runs[k].iter().max_by(|a, b| a.0.total_cmp(&b.0)).expect("a round");
        best.1.iter().for_each(|l| println!("{l}"));
        let (low, high) =
            runs[k].iter().fold((f64::MAX, 0f64), |(lo, hi), r| (lo.min(r.0), hi.max(r.0)));
        println!("  --jobs {jobs} over {rounds} rounds: {low:.0}-{high:.0} MB/s (the best above)");
        rates.push(best.0);
    }
    let per_round: Vec<String> =
        runs[0].iter().zip(&runs[1]).map(|(one, two)| format!("{:.2}", two.0 / one.0)).collect();
    // What a second core gives work that shares nothing. On a VM whose two cores share a
    // physical one, this is well under 2.
    let mb_file = std::fs::metadata(file).unwrap().len() as f64 / 1e6;
    let together = (0..rounds).map(|_| pair_rate(file, mb_file)).fold(0.0, f64::max);
    let machine = together / rates[0];
    println!(
        "  --jobs 2 / --jobs 1: {:.2}x (round by round: {}); two --jobs 1 ingests at once (started together, the best of {rounds}): {together:.0} MB/s together, {machine:.2}x one alone (what this machine's second core gives independent work), of which --jobs 2 reaches {:.0} %",
        rates[1] / rates[0],
        per_round.join(", "),
        100.0 * rates[1] / together,
    );
}

/// Two one-worker ingests at once, each in a process of its own, started together once both
/// are warm: both files over the time until the later one is done (the later one's end ran
/// alone). Summing each one's best of two separate runs, as this did before, let a run that
/// found the other process already gone count as one of the pair. MB/s.
fn pair_rate(file: &Path, mb_file: f64) -> f64 {
    use std::io::{BufRead, Write};
    let mut children: Vec<std::process::Child> = (0..2)
        .map(|_| {
            std::process::Command::new(std::env::current_exe().unwrap())
                .env(CHILD, format!("1 0 {}", file.display()))
                .env(PAIRED, "1")
                .stdin(std::process::Stdio::piped())
                .stdout(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    let mut lines: Vec<_> = children
        .iter_mut()
        .map(|c| std::io::BufReader::new(c.stdout.take().unwrap()).lines())
        .collect();
    let mut said = |child: usize, prefix: &str| -> String {
        lines[child]
            .by_ref()
            .find_map(|l| l.unwrap().strip_prefix(prefix).map(str::to_owned))
            .unwrap_or_else(|| panic!("a paired ingest ended before saying {prefix}"))
    };
    for child in 0..2 {
        said(child, "READY");
    }
    for c in &mut children {
        writeln!(c.stdin.as_mut().unwrap(), "go").unwrap();
    }
    let secs = (0..2).map(|child| said(child, "SECS ").parse::<f64>().unwrap()).fold(0.0, f64::max);
    for mut c in children {
        assert!(c.wait().unwrap().success(), "a paired ingest failed");
    }
    2.0 * mb_file / secs
}

/// One child of a pair: an ingest to warm up (as the first of the best of two is), then, once
/// the parent says go, one timed from the call to its return.
fn paired_ingest(file: &Path, jobs: usize) {
    let dir = tempfile::tempdir_in(file.parent().unwrap()).unwrap();
    let once = || {
        let out = dir.path().join("out");
        let started = Instant::now();
        ingest(
            &[file.to_owned()],
            &out,
            &IngestOptions { topics: None, recover: false, jobs, msg_path: None },
            &mut |_, _| {},
        )
        .unwrap();
        let secs = started.elapsed().as_secs_f64();
        std::fs::remove_dir_all(&out).unwrap();
        secs
    };
    once();
    // Standard output is line-buffered, piped or not: the parent reads this at once.
    println!("READY");
    // No word (the parent gone, its pipe closed): no timed run.
    if std::io::stdin().read_line(&mut String::new()).unwrap() == 0 {
        return;
    }
    println!("SECS {}", once());
}

/// One ingest with `jobs` workers (the best of two runs), in a process of its own. MB/s.
fn ingest_once(file: &Path, jobs: usize, mb_file: f64, read_rate: f64) -> f64 {
    let dir = tempfile::tempdir_in(file.parent().unwrap()).unwrap();
    // Timed from the call to its return: measuring and removing the output (the kernel freeing
    // its page cache on one thread) is not the ingest's.
    let (secs, (rec, parquet, cpu)) = fastest(2, || {
        let out = dir.path().join("out");
        let cpu_before = cpu_seconds();
        let started = Instant::now();
        let rec = ingest(
            &[file.to_owned()],
            &out,
            &IngestOptions { topics: None, recover: false, jobs, msg_path: None },
            &mut |_, _| {},
        )
        .unwrap();
        let secs = started.elapsed().as_secs_f64();
        let cpu = cpu_seconds() - cpu_before;
        let parquet: u64 = std::fs::read_dir(out.join("topics"))
            .unwrap()
            .flatten()
            .map(|e| e.metadata().unwrap().len())
            .sum();
        std::fs::remove_dir_all(&out).unwrap();
        (secs, (rec, parquet, cpu))
    });
    let rate = mb_file / secs;
    // Per core: of the CPU time the process used (the reading thread runs beside the workers).
    let per_core = mb_file / cpu;
    println!(
        "ingest --jobs {jobs}: {} messages in {secs:.2} s = {rate:.0} MB/s of recording, {:.0} k messages/s; {:.2} cores busy, {per_core:.0} MB/s per busy core ({:.0} % of reading alone); Parquet {:.0} MB, peak RSS {:.0} MB",
        rec.message_count,
        rec.message_count as f64 / secs / 1e3,
        cpu / secs,
        100.0 * per_core / read_rate,
        parquet as f64 / 1e6,
        kb("VmHWM:") as f64 / 1e3,
    );
    let p = &rec.phases;
    let reading = secs - p.workers - p.append - p.finish;
    let wall = [
        ("reading", reading),
        ("batching", p.append),
        ("closing", p.finish),
        ("the workers' steps", p.workers),
    ];
    let wall: Vec<String> =
        wall.iter().map(|(name, t)| format!("{name} {:.0} %", 100.0 * t / secs)).collect();
    // The workers' time, of all the time `jobs` workers had: what they spent it on, and idle.
    let capacity = secs * jobs as f64;
    let idle = capacity - p.expand - p.decode - p.encode;
    let steps = [
        ("expanding", p.expand),
        ("decoding", p.decode),
        ("Parquet encoding", p.encode),
        ("idle", idle),
    ];
    let work: Vec<String> =
        steps.iter().map(|(name, t)| format!("{name} {:.0} %", 100.0 * t / capacity)).collect();
    let bound = match steps.iter().max_by(|a, b| a.1.total_cmp(&b.1)).expect("steps").0 {
        "idle" => "idle workers (waiting for the reading thread or for one long task)",
        step => step,
    };
    println!(
        "  wall (of the best run): {}; workers' time: {}; bound by {bound}",
        wall.join(", "),
        work.join(", ")
    );
    rate
}
