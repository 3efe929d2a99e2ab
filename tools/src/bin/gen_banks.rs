//! Regenerates every bank under `samples/` from its patch under `samples/synth/`.
//!
//! Usage: `cargo run --release -p animaudio-tools --bin gen_banks [-- --check]
//! [--threads N] [--speedup] [PATCH_NAME...]`
//!
//! Without `--check` it writes each clip (16-bit WAV, atomically: a temporary file
//! renamed over the target). With `--check` it writes nothing and fails if any
//! committed WAV differs from what its patch renders — the same comparison the
//! `banks` test makes. Either way it lists WAVs in a bank directory that no patch
//! makes (stale files to delete by hand) and the size of `samples/`.
//!
//! Clips render in parallel on `--threads` threads (default: every core). Every
//! variation of every patch is planned first (`Patch::plan_bank_variation`: a
//! variation is one job, or one job per take for a model that draws all its random
//! numbers up front, as the engine's loop set does), and then all the jobs of all
//! patches run heaviest first, each thread taking the next job as it frees up; the
//! thread that ends a variation's last job normalises and encodes that variation.
//! Variations draw from seeds of their own and jobs hold their random numbers, so
//! the bytes do not depend on the order or the thread count. `--speedup` writes
//! nothing: it renders every bank on one thread and then on every core in the same
//! run, checks that both made the same bytes, and prints the wall and CPU times and
//! their ratios (on a shared machine the CPU time shows how much of the second core
//! the run was given).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use animaudio::synth::{BankFile, FinishVariation, Patch, PatchError, Problem, Take, TakeJob};

/// Largest size of `samples/` in bytes.
const BUDGET: u64 = 16 * 1024 * 1024;

/// One variation of a patch.
#[derive(Clone, Copy)]
struct Job {
    patch: usize,
    variation: u32,
}

/// What a variation made and the CPU time it took (planning, its jobs, finishing).
type Made = (Result<Option<Vec<BankFile>>, PatchError>, Duration);

/// How a run went besides what it made.
struct Timing {
    wall: Duration,
    /// CPU time of the whole process.
    cpu: Duration,
    /// CPU time of each pool thread.
    per_thread: Vec<Duration>,
    /// CPU time of the longest job.
    longest: Duration,
    /// Jobs run.
    jobs: usize,
}

fn main() -> ExitCode {
    let mut check = false;
    let mut speedup = false;
    let mut threads = None;
    let mut only = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--check" => check = true,
            "--speedup" => speedup = true,
            "--threads" => match args.next().and_then(|n| n.parse::<usize>().ok()) {
                Some(n) if n > 0 => threads = Some(n),
                _ => {
                    eprintln!("error: --threads needs a whole number of threads above 0");
                    return ExitCode::FAILURE;
                }
            },
            "-h" | "--help" => {
                println!("gen_banks [--check] [--threads N] [--speedup] [PATCH_NAME...]");
                return ExitCode::SUCCESS;
            }
            _ => only.push(a),
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let samples = root.join("samples");
    let paths = match patch_files(&samples.join("synth")) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {}: {e}", samples.join("synth").display());
            return ExitCode::FAILURE;
        }
    };
    let mut failed = false;
    let mut patches = Vec::new();
    for path in paths {
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
        if !only.is_empty() && !only.iter().any(|o| Some(o) == stem.as_ref()) {
            continue;
        }
        match Patch::load(&path) {
            Ok(p) if p.output_dir().is_none() => {
                println!("{}: no output directory, skipped", path.display());
            }
            Ok(p) => patches.push((stem.unwrap_or_default(), p)),
            Err(e) => {
                eprintln!("{e}");
                failed = true;
            }
        }
    }
    let jobs: Vec<Job> = patches
        .iter()
        .enumerate()
        .flat_map(|(patch, (_, p))| {
            (0..p.file.variations.max(1)).map(move |variation| Job { patch, variation })
        })
        .collect();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if speedup {
        return speedup_table(&patches, &jobs, threads.unwrap_or(cores));
    }
    let (made, _) = run(&patches, &jobs, threads.unwrap_or(cores));

    let mut made_files = BTreeSet::new();
    let mut dirs = BTreeSet::new();
    for (index, (stem, patch)) in patches.iter().enumerate() {
        let mut bytes = 0;
        let mut differ = 0;
        let mut clips = 0;
        let mut busy = Duration::ZERO;
        let mut patch_failed = false;
        for ((result, t), _) in made.iter().zip(&jobs).filter(|(_, j)| j.patch == index) {
            busy += *t;
            let files = match result {
                Ok(Some(f)) => f,
                Ok(None) => continue,
                Err(e) => {
                    if !patch_failed {
                        eprintln!("{e}");
                    }
                    patch_failed = true;
                    continue;
                }
            };
            for (file, data) in files {
                clips += 1;
                bytes += data.len();
                made_files.insert(file.canonicalize().unwrap_or_else(|_| file.clone()));
                if let Some(d) = file.parent() {
                    dirs.insert(d.to_owned());
                }
                if check {
                    if std::fs::read(file).ok().as_deref() != Some(data.as_slice()) {
                        eprintln!(
                            "{}: differs from its patch {}",
                            file.display(),
                            patch.path.display()
                        );
                        differ += 1;
                    }
                } else if let Err(e) = write_atomic(file, data) {
                    eprintln!("error: {}: {e}", file.display());
                    failed = true;
                }
            }
        }
        failed |= differ > 0 || patch_failed;
        if patch_failed {
            continue;
        }
        println!(
            "{stem:<28} {clips:>3} clip(s) {bytes:>9} bytes  {:>7.2} s{}",
            busy.as_secs_f64(),
            if differ > 0 {
                format!("  {differ} DIFFER")
            } else {
                String::new()
            }
        );
    }
    for dir in &dirs {
        for wav in wavs(dir) {
            let canon = wav.canonicalize().unwrap_or_else(|_| wav.clone());
            if only.is_empty() && !made_files.contains(&canon) {
                println!("stale: {} is made by no patch", wav.display());
            }
        }
    }
    let size = dir_size(&samples);
    println!(
        "samples/: {:.2} MB of {:.0} MB",
        size as f64 / 1048576.0,
        BUDGET as f64 / 1048576.0
    );
    if size > BUDGET {
        eprintln!("error: samples/ is over its budget");
        failed = true;
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

/// A variation whose jobs are running: their results so far, in job order.
struct Pending<'a> {
    results: Vec<Option<Result<Vec<Take>, Problem>>>,
    left: usize,
    finish: Option<FinishVariation<'a>>,
    busy: Duration,
}

/// Render every variation on `threads` threads; what each made, in `variations`'
/// order, and how the run went.
fn run(patches: &[(String, Patch)], variations: &[Job], threads: usize) -> (Vec<Made>, Timing) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool");
    let (wall0, cpu0) = (Instant::now(), cpu_time());
    let made: Vec<Mutex<Option<Made>>> = variations.iter().map(|_| Mutex::new(None)).collect();
    let mut pending = Vec::new();
    // Every job of every variation: (cost, variation, index among its jobs, job).
    let mut queue: Vec<(f64, usize, usize, TakeJob)> = Vec::new();
    for (v, j) in variations.iter().enumerate() {
        let t0 = thread_cpu_time();
        let planned = patches[j.patch].1.plan_bank_variation(j.variation);
        let busy = thread_cpu_time().saturating_sub(t0);
        let (jobs, finish) = match planned {
            Ok(Some(p)) => p,
            Ok(None) => {
                *made[v].lock().unwrap() = Some((Ok(None), busy));
                pending.push(None);
                continue;
            }
            Err(e) => {
                *made[v].lock().unwrap() = Some((Err(e), busy));
                pending.push(None);
                continue;
            }
        };
        if jobs.is_empty() {
            let r = finish.bank_files(Vec::new()).map(Some);
            *made[v].lock().unwrap() = Some((r, busy));
            pending.push(None);
            continue;
        }
        pending.push(Some(Mutex::new(Pending {
            results: jobs.iter().map(|_| None).collect(),
            left: jobs.len(),
            finish: Some(finish),
            busy,
        })));
        queue.extend(
            jobs.into_iter()
                .enumerate()
                .map(|(k, job)| (job.cost, v, k, job)),
        );
    }
    // Heaviest first (longest processing time first): a long job started last would
    // leave the other threads idle while it ends the run.
    queue.sort_by(|a, b| b.0.total_cmp(&a.0));
    let n_jobs = queue.len();
    let queue: Vec<Mutex<Option<(usize, usize, TakeJob)>>> = queue
        .into_iter()
        .map(|(_, v, k, job)| Mutex::new(Some((v, k, job))))
        .collect();
    let next = AtomicUsize::new(0);
    let per_thread = Mutex::new(vec![Duration::ZERO; threads]);
    let longest = Mutex::new(Duration::ZERO);
    // One worker per thread, each taking the next job in the queue as it frees up.
    pool.scope(|s| {
        for _ in 0..threads {
            s.spawn(|_| {
                let start = thread_cpu_time();
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(slot) = queue.get(i) else { break };
                    let (v, k, job) = slot.lock().unwrap().take().expect("each job taken once");
                    let t0 = thread_cpu_time();
                    let result = job.run();
                    let t = thread_cpu_time().saturating_sub(t0);
                    {
                        let mut l = longest.lock().unwrap();
                        *l = (*l).max(t);
                    }
                    let done = {
                        let mut p = pending[v]
                            .as_ref()
                            .expect("a planned variation")
                            .lock()
                            .unwrap();
                        p.results[k] = Some(result);
                        p.left -= 1;
                        p.busy += t;
                        (p.left == 0).then(|| {
                            let results: Vec<_> = p.results.drain(..).map(Option::unwrap).collect();
                            (p.finish.take().expect("finished once"), results, p.busy)
                        })
                    };
                    // The variation's last job: normalise and encode it here.
                    if let Some((finish, results, busy)) = done {
                        let t0 = thread_cpu_time();
                        let r = finish.bank_files(results).map(Some);
                        let busy = busy + thread_cpu_time().saturating_sub(t0);
                        *made[v].lock().unwrap() = Some((r, busy));
                    }
                }
                let thread = rayon::current_thread_index().unwrap_or(0).min(threads - 1);
                per_thread.lock().unwrap()[thread] += thread_cpu_time().saturating_sub(start);
            });
        }
    });
    let made = made
        .into_iter()
        .map(|m| m.into_inner().unwrap().expect("every variation made"))
        .collect();
    let timing = Timing {
        wall: wall0.elapsed(),
        cpu: cpu_time().saturating_sub(cpu0),
        per_thread: per_thread.into_inner().unwrap(),
        longest: longest.into_inner().unwrap(),
        jobs: n_jobs,
    };
    (made, timing)
}

/// Every bank on one thread, then on `threads`, in one run: the times and ratios.
fn speedup_table(patches: &[(String, Patch)], variations: &[Job], threads: usize) -> ExitCode {
    let (one, t1) = run(patches, variations, 1);
    let (many, tn) = run(patches, variations, threads);
    println!(
        "gen_banks --speedup: {} variations of {} patches in {} jobs; 1 thread, then {threads} (this machine: {} cores, shared)",
        variations.len(),
        patches.len(),
        t1.jobs,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    let same = one.iter().zip(&many).all(|((a, _), (b, _))| match (a, b) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    });
    // How evenly the jobs shared out: the speed-up the run would have had with a
    // core of its own per thread (total CPU time over the busiest thread's).
    let busiest = tn.per_thread.iter().max().copied().unwrap_or_default();
    let total: Duration = tn.per_thread.iter().sum();
    println!(
        "   {:<10} {:>10} {:>10} {:>12}",
        "threads", "wall s", "CPU s", "CPU / wall"
    );
    for (n, t) in [(1, &t1), (threads, &tn)] {
        // CPU / wall is the cores the run was given on average (at most `n`).
        println!(
            "   {n:<10} {:>10.2} {:>10.2} {:>12.2}",
            t.wall.as_secs_f64(),
            t.cpu.as_secs_f64(),
            t.cpu.as_secs_f64() / t.wall.as_secs_f64()
        );
    }
    println!(
        "   speed-up (wall, 1 thread / {threads}): {:.2}× (target ≥ 1.8×)",
        t1.wall.as_secs_f64() / tn.wall.as_secs_f64()
    );
    println!(
        "   CPU time ({threads} threads / 1): {:.2}× (1.00 = no parallel overhead); \
         longest job {:.2} s of {:.2} s",
        tn.cpu.as_secs_f64() / t1.cpu.as_secs_f64(),
        t1.longest.as_secs_f64(),
        t1.wall.as_secs_f64()
    );
    println!(
        "   shared out: the busiest of {threads} threads did {:.2} s of {:.2} s CPU: {:.2}× with a free core per thread",
        busiest.as_secs_f64(),
        total.as_secs_f64(),
        total.as_secs_f64() / busiest.as_secs_f64()
    );
    println!(
        "   same bytes on 1 and {threads} threads: {}",
        if same { "yes" } else { "NO" }
    );
    if same {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// CPU time of the calling thread so far.
fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: as in `cpu_time`.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// CPU time of the whole process so far (every thread, user and system).
fn cpu_time() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant the
    // platform defines.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

fn patch_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

fn wavs(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("wav")))
        .collect();
    v.sort();
    v
}

fn dir_size(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(Result::ok)
        .map(|e| match e.metadata() {
            Ok(m) if m.is_dir() => dir_size(&e.path()),
            Ok(m) => m.len(),
            Err(_) => 0,
        })
        .sum()
}

fn write_atomic(path: &Path, data: &[u8]) -> std::io::Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    let tmp = path.with_extension("wav.tmp");
    std::fs::write(&tmp, data)?;
    std::fs::rename(&tmp, path)
}
