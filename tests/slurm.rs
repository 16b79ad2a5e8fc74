//! README's Slurm job array, run as written on a real one-node Slurm cluster that the test starts
//! itself: `munged`, `slurmctld` and `slurmd` with their configuration, keys, sockets, state and
//! logs in a temporary directory and on private ports, so nothing system-wide is used or changed.
//! The script is read from README.md's code block (resized to a few shards over
//! `manifests/ci-tiny.toml`), so README and test cannot drift apart. The merged shards must equal a
//! single `generate` run byte for byte, also after a task killed mid-run is resubmitted with
//! `--resume`.
//!
//! The daemons need root and Debian's `slurm-wlm` and `munge` (`bash .ci/setup` installs them);
//! where either is missing the test fails and says so.

use std::collections::BTreeMap;
use std::fs;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::util::{assert_same_tree, generate_tiny, recipe, temp_dir};

/// Array tasks in the test (README's example has 64): ci-tiny's 4 + 4 samples, one of each a task.
const SHARDS: usize = 4;
/// How long a daemon may take to come up, and a submitted job to end.
const START_TIMEOUT: Duration = Duration::from_secs(60);
const JOB_TIMEOUT: Duration = Duration::from_secs(180);
/// Job states after which a job changes no more.
const FINAL_STATES: [&str; 9] = [
    "COMPLETED",
    "FAILED",
    "CANCELLED",
    "TIMEOUT",
    "NODE_FAIL",
    "PREEMPTED",
    "OUT_OF_MEMORY",
    "BOOT_FAIL",
    "DEADLINE",
];

#[test]
fn readme_slurm_job_array_merges_to_the_single_run_also_after_a_killed_task_resumes() {
    let example = ReadmeJobArray::read();
    let cluster = Cluster::start();
    let reference = temp_dir();
    generate_tiny(reference.path(), &[]);

    // As README says: the array, then the merge once it has finished.
    let clean = cluster.work_dir("clean");
    fs::write(clean.join("job.sh"), &example.script).unwrap();
    let array = cluster.submit(&clean, &["job.sh"]);
    let merge = cluster.submit(
        &clean,
        &[
            &format!("--dependency=afterok:{array}"),
            "--wrap",
            &example.merge,
        ],
    );
    cluster.expect_completed(&clean, &array, SHARDS);
    cluster.expect_completed(&clean, &merge, 1);
    assert_same_tree(&clean.join(&example.merged_dir), reference.path());

    // A task killed after it wrote samples fails; rerun alone with --resume, it completes the
    // shard, and the merge is again the single run.
    let killed = cluster.work_dir("killed");
    fs::write(killed.join("job.sh"), &example.script).unwrap();
    fs::write(killed.join("resume.sh"), example.resume_script()).unwrap();
    let array = cluster.submit(&killed, &["job.sh"]);
    let task = kill_a_task_mid_run(&cluster, &killed);
    let states = cluster.wait_for(&killed, &array);
    let expected: BTreeMap<String, String> = (0..SHARDS)
        .map(|k| {
            let state = if k == task { "FAILED" } else { "COMPLETED" };
            (k.to_string(), state.to_string())
        })
        .collect();
    assert_eq!(
        states,
        expected,
        "array tasks after killing task {task}\n{}",
        cluster.diagnostics(&killed)
    );
    let shard = killed.join(format!("shards/{task}"));
    let manifest = fs::read_to_string(shard.join("dataset.json")).unwrap_or_default();
    assert!(
        holds_a_record(&shard) && manifest.contains("\"complete\": false"),
        "task {task} should have been killed after its first record and before its shard was \
         complete; its dataset.json:\n{manifest}"
    );
    let rerun = cluster.submit(&killed, &[&format!("--array={task}"), "resume.sh"]);
    cluster.expect_completed(&killed, &rerun, 1);
    let merge = cluster.submit(
        &killed,
        &[
            &format!("--dependency=afterok:{rerun}"),
            "--wrap",
            &example.merge,
        ],
    );
    cluster.expect_completed(&killed, &merge, 1);
    assert_same_tree(&killed.join(&example.merged_dir), reference.path());
}

/// README.md's job script, resized from its N shards to `SHARDS` over ci-tiny, and its merge line.
struct ReadmeJobArray {
    script: String,
    merge: String,
    /// The directory the merge line writes, relative to the submission directory.
    merged_dir: String,
}

impl ReadmeJobArray {
    fn read() -> Self {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md");
        let readme = fs::read_to_string(&path).unwrap();
        let block = readme
            .split_once("**Slurm job array**")
            .and_then(|(_, rest)| rest.split_once("```sh\n"))
            .and_then(|(_, rest)| rest.split_once("```"))
            .map(|(block, _)| block)
            .expect("README.md has a ```sh block after \"**Slurm job array**\"");
        let shards: usize = block
            .split_once("--shard auto/")
            .and_then(|(_, rest)| rest.split(|c: char| !c.is_ascii_digit()).next())
            .and_then(|digits| digits.parse().ok())
            .expect("README's job script has `--shard auto/N`");
        let resize = [
            (
                format!("--array=0-{}", shards - 1),
                format!("--array=0-{}", SHARDS - 1),
            ),
            (format!("auto/{shards}"), format!("auto/{SHARDS}")),
            ("manifests/pdhuman.toml".to_string(), recipe("ci-tiny.toml")),
        ];
        let script = resize.iter().fold(block.to_string(), |script, (from, to)| {
            assert_eq!(
                script.matches(from.as_str()).count(),
                1,
                "README's job script should hold {from:?} once (tests/slurm.rs resizes it):\n{block}"
            );
            script.replace(from.as_str(), to)
        });
        let merge = script
            .lines()
            .find_map(|line| line.strip_prefix("# afterwards, once: "))
            .expect("README's job script ends with `# afterwards, once: pdhuman merge ...`")
            .to_string();
        let merged_dir = merge
            .split_whitespace()
            .skip_while(|word| *word != "--out")
            .nth(1)
            .expect("README's merge line has `--out DIR`")
            .to_string();
        Self {
            script,
            merge,
            merged_dir,
        }
    }

    /// The script as README says a failed task is rerun: its generate line with `--resume`.
    fn resume_script(&self) -> String {
        let lines: Vec<String> = self
            .script
            .lines()
            .map(|line| {
                if line.starts_with("pdhuman generate ") {
                    format!("{line} --resume")
                } else {
                    line.to_string()
                }
            })
            .collect();
        assert!(
            lines.iter().any(|line| line.ends_with(" --resume")),
            "README's job script has no `pdhuman generate` line:\n{}",
            self.script
        );
        lines.join("\n") + "\n"
    }
}

/// SIGKILLs the `pdhuman generate` of one array task in `work` once its shard holds a record and
/// before the shard is complete; returns the task's index. The process is stopped (SIGSTOP) while
/// that is checked, so it cannot finish in between; a task that finished before it could be caught
/// (its last records and files take a fraction of a second) is let go on, and the next one tried.
fn kill_a_task_mid_run(cluster: &Cluster, work: &Path) -> usize {
    let work_path = fs::canonicalize(work).unwrap();
    for task in 0..SHARDS {
        let shard = work.join(format!("shards/{task}"));
        let deadline = Instant::now() + JOB_TIMEOUT;
        let pid = loop {
            if let Some(pid) = generate_process(&work_path, &format!("shards/{task}")) {
                break pid;
            }
            assert!(
                Instant::now() < deadline,
                "task {task}'s pdhuman generate did not start\n{}",
                cluster.diagnostics(work)
            );
            std::thread::sleep(Duration::from_millis(5));
        };
        let alive = || Path::new(&format!("/proc/{pid}")).exists();
        while alive() && !holds_a_record(&shard) {
            std::thread::sleep(Duration::from_millis(1));
        }
        if !signal(pid, "STOP") {
            continue; // it has ended
        }
        let manifest = fs::read_to_string(shard.join("dataset.json")).unwrap_or_default();
        if manifest.contains("\"complete\": true") {
            signal(pid, "CONT");
            continue;
        }
        assert!(signal(pid, "KILL"), "cannot SIGKILL pid {pid}");
        return task;
    }
    panic!(
        "every task finished before it could be killed after its first record\n{}",
        cluster.diagnostics(work)
    );
}

/// Sends SIG`name` to `pid` (a process that Slurm, not the test, started); false if none has it.
fn signal(pid: u32, name: &str) -> bool {
    Command::new("sh")
        .args(["-c", "kill -s \"$0\" \"$1\"", name, &pid.to_string()])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|status| status.success())
}

/// The pid of the `pdhuman generate --out OUT_ARG` running in `work`, if there is one.
fn generate_process(work: &Path, out_arg: &str) -> Option<u32> {
    fs::read_dir("/proc").ok()?.flatten().find_map(|entry| {
        let pid: u32 = entry.file_name().to_str()?.parse().ok()?;
        if fs::read_link(entry.path().join("cwd")).ok()? != work {
            return None;
        }
        let cmdline = fs::read(entry.path().join("cmdline")).ok()?;
        let args: Vec<&[u8]> = cmdline.split(|b| *b == 0).collect();
        let runs_generate = args.get(1) == Some(&&b"generate"[..]);
        let writes_shard = args
            .windows(2)
            .any(|pair| pair[0] == b"--out" && pair[1] == out_arg.as_bytes());
        (runs_generate && writes_shard).then_some(pid)
    })
}

/// Whether a shard directory's journal holds at least one sample's record.
fn holds_a_record(shard: &Path) -> bool {
    ["train", "test"].iter().any(|split| {
        fs::metadata(shard.join(format!("samples/{split}.jsonl"))).is_ok_and(|m| m.len() > 0)
    })
}

/// A one-node Slurm cluster in a temporary directory. Dropping it cancels the jobs it ran and
/// stops the daemons it started, by their pids, whether the test passed or not.
struct Cluster {
    dir: tempfile::TempDir,
    programs: Programs,
    /// Started in order (munged, slurmctld, slurmd); stopped in reverse.
    daemons: Vec<(&'static str, Child)>,
    jobs: std::cell::RefCell<Vec<String>>,
}

/// The Slurm and MUNGE programs, found where Debian installs them or on PATH.
struct Programs {
    munged: PathBuf,
    mungekey: PathBuf,
    slurmctld: PathBuf,
    slurmd: PathBuf,
    sbatch: PathBuf,
    scontrol: PathBuf,
    scancel: PathBuf,
    sinfo: PathBuf,
    squeue: PathBuf,
}

impl Programs {
    fn find() -> Self {
        let find = |name: &str| {
            let path = std::env::var("PATH").unwrap_or_default();
            std::env::split_paths(&path)
                .chain(["/usr/sbin", "/sbin", "/usr/bin"].map(PathBuf::from))
                .map(|dir| dir.join(name))
                .find(|candidate| candidate.is_file())
                .unwrap_or_else(|| {
                    panic!(
                        "the Slurm test needs `{name}`, which is neither on PATH nor in /usr/sbin: \
                         install Debian's slurm-wlm and munge (bash .ci/setup does)"
                    )
                })
        };
        Self {
            munged: find("munged"),
            mungekey: find("mungekey"),
            slurmctld: find("slurmctld"),
            slurmd: find("slurmd"),
            sbatch: find("sbatch"),
            scontrol: find("scontrol"),
            scancel: find("scancel"),
            sinfo: find("sinfo"),
            squeue: find("squeue"),
        }
    }
}

impl Cluster {
    fn start() -> Self {
        let euid = fs::metadata("/proc/self")
            .map(|m| m.uid())
            .unwrap_or(u32::MAX);
        assert!(
            euid == 0,
            "the Slurm test must run as root (slurmd runs jobs as their user, munged as the munge \
             user); it runs as uid {euid}"
        );
        let programs = Programs::find();
        let (munge_uid, munge_gid) = munge_user();
        // In /tmp whatever TMPDIR says: munged, as the munge user, must reach its socket through
        // every parent directory, and a socket's path must stay under 108 bytes.
        let dir = tempfile::Builder::new()
            .prefix("pdhuman-slurm-")
            .tempdir_in("/tmp")
            .expect("a temporary directory in /tmp");
        fs::set_permissions(dir.path(), fs::Permissions::from_mode(0o755)).unwrap();
        let mut cluster = Self {
            dir,
            programs,
            daemons: Vec::new(),
            jobs: Default::default(),
        };
        let root = cluster.dir.path().to_path_buf();

        let munge = root.join("munge");
        fs::create_dir(&munge).unwrap();
        fs::set_permissions(&munge, fs::Permissions::from_mode(0o755)).unwrap();
        std::os::unix::fs::chown(&munge, Some(munge_uid), Some(munge_gid)).unwrap();
        let key = munge.join("munge.key");
        let made = Command::new(&cluster.programs.mungekey)
            .arg("--create")
            .arg(format!("--keyfile={}", key.display()))
            .uid(munge_uid)
            .gid(munge_gid)
            .output()
            .expect("mungekey runs");
        assert!(made.status.success(), "mungekey: {}", output_text(&made));
        let socket = munge.join("munge.socket");
        let mut munged = Command::new(&cluster.programs.munged);
        munged
            .arg("--foreground")
            .arg(format!("--socket={}", socket.display()))
            .arg(format!("--key-file={}", key.display()))
            .arg(format!("--pid-file={}", munge.join("munged.pid").display()))
            .arg(format!("--log-file={}", munge.join("munged.log").display()))
            .arg(format!(
                "--seed-file={}",
                munge.join("munged.seed").display()
            ))
            .uid(munge_uid)
            .gid(munge_gid);
        cluster.spawn("munged", munged);
        cluster.wait_until("munged's socket", |_| socket.exists());

        let conf = root.join("slurm.conf");
        let (host, node) = node_definition(&cluster.programs);
        fs::write(&conf, slurm_conf(&root, &socket, &host, &node)).unwrap();
        for state_dir in ["slurmctld-state", "slurmd-spool"] {
            fs::create_dir(root.join(state_dir)).unwrap();
        }
        let mut slurmctld = Command::new(&cluster.programs.slurmctld);
        slurmctld.arg("-D").arg("-f").arg(&conf);
        cluster.spawn("slurmctld", slurmctld);
        cluster.wait_until("slurmctld to answer", |cluster| {
            cluster
                .client(&cluster.programs.scontrol)
                .arg("ping")
                .output()
                .is_ok_and(|out| String::from_utf8_lossy(&out.stdout).contains("is UP"))
        });
        let mut slurmd = Command::new(&cluster.programs.slurmd);
        slurmd.arg("-D").arg("-f").arg(&conf);
        cluster.spawn("slurmd", slurmd);
        cluster.wait_until("the node to be idle", |cluster| {
            cluster
                .client(&cluster.programs.sinfo)
                .args(["--noheader", "--Node", "--format=%T"])
                .output()
                .is_ok_and(|out| String::from_utf8_lossy(&out.stdout).trim() == "idle")
        });

        // Jobs find the built binary as README's script calls it: `pdhuman` on PATH.
        let bin = root.join("bin");
        fs::create_dir(&bin).unwrap();
        std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_pdhuman"), bin.join("pdhuman")).unwrap();
        cluster
    }

    /// Starts a daemon in the foreground, its output in `NAME.out`.
    fn spawn(&mut self, name: &'static str, mut command: Command) {
        let out = fs::File::create(self.dir.path().join(format!("{name}.out"))).unwrap();
        let child = command
            .stdin(Stdio::null())
            .stdout(out.try_clone().unwrap())
            .stderr(out)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        self.daemons.push((name, child));
    }

    /// Polls `ready` until it holds, failing with the logs if a daemon exits or time runs out.
    fn wait_until(&mut self, what: &str, ready: impl Fn(&Self) -> bool) {
        let deadline = Instant::now() + START_TIMEOUT;
        while !ready(self) {
            let exited = self
                .daemons
                .iter_mut()
                .find_map(|(name, child)| Some((*name, child.try_wait().ok()??)));
            if let Some((name, status)) = exited {
                panic!(
                    "{name} exited ({status}) while waiting for {what}\n{}",
                    self.diagnostics(self.dir.path())
                );
            }
            assert!(
                Instant::now() < deadline,
                "timed out waiting for {what}\n{}",
                self.diagnostics(self.dir.path())
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// A Slurm client command aimed at this cluster, with the built binary first on PATH (sbatch
    /// passes its environment on to the job).
    fn client(&self, program: &Path) -> Command {
        let path = std::env::var_os("PATH").unwrap_or_default();
        let mut dirs = vec![self.dir.path().join("bin")];
        dirs.extend(std::env::split_paths(&path));
        let mut command = Command::new(program);
        command
            .env("SLURM_CONF", self.dir.path().join("slurm.conf"))
            .env("PATH", std::env::join_paths(dirs).unwrap())
            .env(
                "XDG_RUNTIME_DIR",
                std::env::var("XDG_RUNTIME_DIR").unwrap_or_else(|_| "/tmp".into()),
            );
        command
    }

    /// A fresh directory to submit from (the jobs' working directory).
    fn work_dir(&self, name: &str) -> PathBuf {
        let work = self.dir.path().join(name);
        fs::create_dir(&work).unwrap();
        work
    }

    /// `sbatch ARGS` from `work`; returns the job id.
    fn submit(&self, work: &Path, args: &[&str]) -> String {
        let out = self
            .client(&self.programs.sbatch)
            .arg("--parsable")
            .args(args)
            .current_dir(work)
            .output()
            .expect("sbatch runs");
        assert!(
            out.status.success(),
            "sbatch {args:?}: {}\n{}",
            output_text(&out),
            self.diagnostics(work)
        );
        let id = String::from_utf8_lossy(&out.stdout).trim().to_string();
        self.jobs.borrow_mut().push(id.clone());
        id
    }

    /// Waits until every task of job `id` has ended; returns each one's state by array index
    /// ("" for a job that is not an array).
    fn wait_for(&self, work: &Path, id: &str) -> BTreeMap<String, String> {
        let deadline = Instant::now() + JOB_TIMEOUT;
        loop {
            let out = self
                .client(&self.programs.scontrol)
                .args(["--oneliner", "show", "job", id])
                .output()
                .expect("scontrol runs");
            let text = String::from_utf8_lossy(&out.stdout);
            let tasks: Vec<BTreeMap<&str, &str>> = text
                .lines()
                .map(|line| {
                    line.split_whitespace()
                        .filter_map(|field| field.split_once('='))
                        .collect()
                })
                .collect();
            let ended = |task: &BTreeMap<&str, &str>| {
                task.get("JobState")
                    .is_some_and(|state| FINAL_STATES.contains(state))
            };
            if out.status.success() && !tasks.is_empty() && tasks.iter().all(ended) {
                return tasks
                    .iter()
                    .map(|task| {
                        let index = task.get("ArrayTaskId").copied().unwrap_or_default();
                        (index.to_string(), task["JobState"].to_string())
                    })
                    .collect();
            }
            assert!(
                Instant::now() < deadline,
                "job {id} did not end in {JOB_TIMEOUT:?}:\n{text}\n{}",
                self.diagnostics(work)
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// Waits for job `id` and requires its `tasks` tasks to have completed.
    fn expect_completed(&self, work: &Path, id: &str, tasks: usize) {
        let states = self.wait_for(work, id);
        assert!(
            states.len() == tasks && states.values().all(|state| state == "COMPLETED"),
            "job {id}: expected {tasks} completed task(s), found {states:?}\n{}",
            self.diagnostics(work)
        );
    }

    /// The daemons' logs (with `-D`, each copies its log to its output) and the job outputs in
    /// `work`, for a failure message.
    fn diagnostics(&self, work: &Path) -> String {
        let root = self.dir.path();
        let mut files: Vec<PathBuf> = self
            .daemons
            .iter()
            .map(|(name, _)| root.join(format!("{name}.out")))
            .collect();
        let mut outputs: Vec<PathBuf> = fs::read_dir(work)
            .map(|entries| entries.flatten().map(|e| e.path()).collect())
            .unwrap_or_default();
        outputs.retain(|p| p.extension().is_some_and(|ext| ext == "out"));
        outputs.sort();
        files.extend(outputs);
        files
            .iter()
            .filter_map(|file| {
                let text = fs::read_to_string(file)
                    .ok()
                    .filter(|text| !text.is_empty())?;
                let lines: Vec<&str> = text.lines().collect();
                let tail = lines[lines.len().saturating_sub(25)..].join("\n");
                Some(format!("--- {} (last lines)\n{tail}\n", file.display()))
            })
            .collect()
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // A failed test can leave jobs running: cancel them while slurmd can still end them.
        let jobs = self.jobs.borrow().clone();
        let running = !jobs.is_empty()
            && self.daemons.iter_mut().any(|(name, child)| {
                *name == "slurmd" && child.try_wait().is_ok_and(|s| s.is_none())
            });
        if running {
            let _ = self.client(&self.programs.scancel).args(&jobs).output();
            let deadline = Instant::now() + Duration::from_secs(10);
            while Instant::now() < deadline
                && self
                    .client(&self.programs.squeue)
                    .arg("--noheader")
                    .output()
                    .is_ok_and(|out| !out.stdout.is_empty())
            {
                std::thread::sleep(Duration::from_millis(100));
            }
        }
        // SIGTERM, so each daemon ends its own helpers (slurmctld's slurmscriptd); SIGKILL if
        // one is still there after a while.
        for (_, child) in self.daemons.iter_mut().rev() {
            signal(child.id(), "TERM");
            let deadline = Instant::now() + Duration::from_secs(10);
            while child.try_wait().is_ok_and(|status| status.is_none()) && Instant::now() < deadline
            {
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// The munge user's uid and gid, from /etc/passwd (Debian's munge package creates the user).
fn munge_user() -> (u32, u32) {
    let passwd = fs::read_to_string("/etc/passwd").unwrap_or_default();
    passwd
        .lines()
        .map(|line| line.split(':').collect::<Vec<_>>())
        .find(|fields| fields.first() == Some(&"munge") && fields.len() > 3)
        .and_then(|fields| Some((fields[2].parse().ok()?, fields[3].parse().ok()?)))
        .expect("the Slurm test runs munged as the `munge` user, which /etc/passwd lacks: install Debian's munge (bash .ci/setup does)")
}

/// This machine's short host name and its definition as a Slurm node: `slurmd -C`'s name (which
/// must be the host name) and CPU layout.
fn node_definition(programs: &Programs) -> (String, String) {
    let out = Command::new(&programs.slurmd)
        .arg("-C")
        .output()
        .expect("slurmd -C runs");
    let text = String::from_utf8_lossy(&out.stdout);
    let fields: Vec<&str> = text
        .lines()
        .next()
        .unwrap_or_default()
        .split_whitespace()
        .filter(|field| !field.starts_with("RealMemory="))
        .collect();
    let hostname = fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    let short = hostname.trim().split('.').next().unwrap_or_default();
    assert!(
        out.status.success() && fields.first() == Some(&format!("NodeName={short}").as_str()),
        "slurmd -C should describe this host ({short}): {}",
        output_text(&out)
    );
    (short.to_string(), fields.join(" "))
}

/// The cluster's configuration: everything under `root`, ports of its own, the node's processes
/// tracked by their parent pids and run as root, CPUs allocated one by one.
fn slurm_conf(root: &Path, munge_socket: &Path, host: &str, node: &str) -> String {
    let [controller_port, node_port] = free_ports();
    let at = |name: &str| root.join(name).display().to_string();
    format!(
        "ClusterName=pdhuman-test
SlurmctldHost={host}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort={controller_port}
SlurmdPort={node_port}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={socket}
StateSaveLocation={state}
SlurmdSpoolDir={spool}
SlurmctldPidFile={ctld_pid}
SlurmdPidFile={d_pid}
SlurmctldLogFile={ctld_log}
SlurmdLogFile={d_log}
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
DependencyParameters=kill_invalid_depend
{node} NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
",
        socket = munge_socket.display(),
        state = at("slurmctld-state"),
        spool = at("slurmd-spool"),
        ctld_pid = at("slurmctld.pid"),
        d_pid = at("slurmd.pid"),
        ctld_log = at("slurmctld.log"),
        d_log = at("slurmd.log"),
    )
}

/// Two TCP ports free on this machine now (the OS's choice, so parallel runs do not collide).
fn free_ports() -> [u16; 2] {
    let listeners = [0; 2].map(|_| std::net::TcpListener::bind("127.0.0.1:0").unwrap());
    listeners.map(|listener| listener.local_addr().unwrap().port())
}

fn output_text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}
