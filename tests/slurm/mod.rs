//! A real one-node Slurm cluster for a test: munged, slurmctld and slurmd on this host, every
//! state, spool, pid, log and socket path under one temporary folder, started inside the
//! test's loopback-only network namespace (call [`crate::netns::enter`] first: the daemons
//! listen on all addresses) and stopped by their pids when the [`Cluster`] is dropped, also
//! when the test fails.
//!
//! One cluster per namespace: the daemons use Slurm's default ports, which only a namespace of
//! its own keeps from colliding with another cluster on the host.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::fmt::Write as _;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The programs the cluster runs, and the Debian packages they come from.
const PROGRAMS: [(&str, &str); 8] = [
    ("munged", "munge"),
    ("slurmctld", "slurmctld"),
    ("slurmd", "slurmd"),
    ("sbatch", "slurm-client"),
    ("squeue", "slurm-client"),
    ("sinfo", "slurm-client"),
    ("scontrol", "slurm-client"),
    ("scancel", "slurm-client"),
];

/// How often the helpers ask Slurm for the state of jobs.
const POLL: Duration = Duration::from_millis(250);
/// How long the daemons get to bring the node to `idle`.
const START_TIMEOUT: Duration = Duration::from_secs(60);
/// How long a daemon gets to exit after SIGTERM before it is killed.
const STOP_TIMEOUT: Duration = Duration::from_secs(10);

/// The absolute path of `name`: on `PATH`, else in the system folders (`/usr/sbin` holds the
/// daemons and may be missing from a user's `PATH`).
fn find_program(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/usr/bin", "/sbin", "/bin"].map(PathBuf::from))
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// Fails the test, saying what to install, unless Slurm's and munge's programs are all there.
pub fn require_installed() {
    let missing: Vec<&str> = PROGRAMS
        .iter()
        .filter(|(p, _)| find_program(p).is_none())
        .map(|(p, _)| *p)
        .collect();
    if !missing.is_empty() {
        let mut packages: Vec<&str> = PROGRAMS
            .iter()
            .filter(|(p, _)| missing.contains(p))
            .map(|(_, pkg)| *pkg)
            .collect();
        packages.dedup();
        panic!(
            "this test runs a one-node Slurm cluster, and {} {} not installed (missing: {}): \
             install Slurm and munge, on Debian or Ubuntu as root \
             `apt-get install -y --no-install-recommends slurmctld slurmd slurm-client munge` \
             (.ci/run does), then run the test again",
            packages.join(", "),
            if packages.len() == 1 { "is" } else { "are" },
            missing.join(", "),
        );
    }
}

fn program(name: &str) -> PathBuf {
    find_program(name).unwrap_or_else(|| {
        require_installed();
        unreachable!("{name} is installed")
    })
}

/// The interfaces of this process's network namespace.
fn interfaces() -> Vec<String> {
    std::fs::read_to_string("/proc/self/net/dev")
        .expect("/proc/self/net/dev")
        .lines()
        .skip(2)
        .filter_map(|l| l.split(':').next().map(|n| n.trim().to_string()))
        .collect()
}

/// A folder for the cluster: under `CARGO_TARGET_TMPDIR`, or under the system's temporary
/// folder when that path would make the munge socket's path too long for a Unix socket.
fn cluster_dir(name: &str) -> PathBuf {
    let leaf = format!("slurm-{name}-{}", std::process::id());
    let target = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(&leaf);
    // sun_path holds 107 bytes; "/munge/munge.socket.2" and slurmd's step sockets
    // ("localhost_JOB.STEP") need about 40 of them.
    if target.as_os_str().len() <= 60 {
        target
    } else {
        std::env::temp_dir().join(leaf)
    }
}

/// The last `n` lines of a file, or why there are none.
fn tail(path: &Path, n: usize) -> String {
    match std::fs::read(path) {
        Ok(bytes) => {
            let text = String::from_utf8_lossy(&bytes);
            let lines: Vec<&str> = text.lines().collect();
            lines[lines.len().saturating_sub(n)..].join("\n")
        }
        Err(e) => format!("({}: {e})", path.display()),
    }
}

/// The node's cores as `slurmd -C` sees them, as slurm.conf keys; the checked two-core
/// layout if it can't tell. Declaring more than the host has would leave the node invalid.
fn node_topology(slurmd: &Path) -> String {
    let checked = "CPUs=2 Boards=1 SocketsPerBoard=1 CoresPerSocket=2 ThreadsPerCore=1";
    let Ok(out) = Command::new(slurmd).arg("-C").output() else {
        return checked.into();
    };
    let text = String::from_utf8_lossy(&out.stdout);
    let fields: BTreeMap<&str, &str> = text
        .split_whitespace()
        .filter_map(|f| f.split_once('='))
        .collect();
    let keys = [
        "CPUs",
        "Boards",
        "SocketsPerBoard",
        "CoresPerSocket",
        "ThreadsPerCore",
    ];
    let values: Option<Vec<String>> = keys
        .iter()
        .map(|k| {
            fields
                .get(k)
                .filter(|v| v.parse::<u32>().is_ok_and(|n| n > 0))
                .map(|v| format!("{k}={v}"))
        })
        .collect();
    values.map_or_else(|| checked.into(), |v| v.join(" "))
}

/// One daemon, run in the foreground (`-D`, `-F`) as this process's child, so that it is
/// reaped here and its pid is known even before it writes its pid file.
struct Daemon {
    name: &'static str,
    child: Child,
    pid_file: PathBuf,
    /// Its log file, if it writes one in the foreground.
    log: Option<PathBuf>,
    /// Its standard output and error (what it says before its log file is open).
    out: PathBuf,
}

impl Daemon {
    fn spawn(
        name: &'static str,
        cmd: &mut Command,
        dir: &Path,
        pid_file: PathBuf,
        log: Option<PathBuf>,
    ) -> Daemon {
        let out = dir.join(format!("log/{name}.out"));
        let file = std::fs::File::create(&out).expect("daemon output file");
        let child = cmd
            .stdin(Stdio::null())
            .stdout(file.try_clone().expect("daemon output file"))
            .stderr(file)
            .spawn()
            .unwrap_or_else(|e| panic!("starting {name}: {e}"));
        Daemon {
            name,
            child,
            pid_file,
            log,
            out,
        }
    }

    fn running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// SIGTERM to the pid in its pid file (the child's own: a foreground daemon writes its
    /// pid), SIGKILL if it has not exited within [`STOP_TIMEOUT`]; reaped either way.
    fn stop(&mut self) {
        if !self.running() {
            return;
        }
        let own = self.child.id();
        let pid = std::fs::read_to_string(&self.pid_file)
            .ok()
            .and_then(|s| s.trim().parse::<u32>().ok())
            .filter(|&p| p == own)
            .unwrap_or(own);
        let _ = Command::new("kill")
            .args(["-TERM", &pid.to_string()])
            .stderr(Stdio::null())
            .status();
        let deadline = Instant::now() + STOP_TIMEOUT;
        while self.running() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
        if self.running() {
            eprintln!("{} (pid {pid}) ignored SIGTERM: killing it", self.name);
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }

    /// The last 40 lines of its log file, or of its output when it has no log (yet).
    fn tails(&self) -> String {
        let file = self
            .log
            .as_ref()
            .filter(|l| std::fs::metadata(l).is_ok_and(|m| m.len() > 0))
            .unwrap_or(&self.out);
        format!(
            "--- {} ({}):\n{}\n",
            self.name,
            file.display(),
            tail(file, 40)
        )
    }
}

/// A job's (or one array task's) line of `scontrol -o show job`.
#[derive(Debug, Clone)]
pub struct Job {
    /// `JobId` (an array task has its own).
    pub id: String,
    /// `ArrayTaskId` of an array's task, `None` for a job that is no array.
    pub array_task: Option<u32>,
    /// `JobState`: COMPLETED, FAILED, CANCELLED, TIMEOUT, ...
    pub state: String,
    /// `ExitCode` as `code:signal`.
    pub exit_code: String,
    /// `Reason` (why it is pending or was not run).
    pub reason: String,
    /// The whole line.
    pub raw: String,
}

impl Job {
    /// True when it ran to its end with exit code 0.
    pub fn succeeded(&self) -> bool {
        self.state == "COMPLETED" && self.exit_code == "0:0"
    }
}

/// A running one-node cluster: node `localhost`, one default partition `test`.
pub struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    /// munged, slurmctld, slurmd: stopped in reverse order.
    daemons: Vec<Daemon>,
    cpus: u32,
    /// From the first daemon's start to the node's `idle`.
    pub started_in: Duration,
}

impl Cluster {
    /// Starts munged, slurmctld and slurmd, and returns once `sinfo` calls the node idle.
    /// `name` names the temporary folder. Panics outside a loopback-only namespace.
    pub fn start(name: &str) -> Cluster {
        require_installed();
        assert!(
            std::env::var_os("LUNAR_DUST_IN_NETNS").is_some() && interfaces() == ["lo"],
            "a Slurm cluster starts only inside a loopback-only network namespace \
             (netns::enter): its daemons listen on all addresses"
        );
        // Slurm resolves the address it listens on with getaddrinfo(AF_INET, AI_ADDRCONFIG),
        // which glibc answers only when some IPv4 address other than 127.0.0.1 is configured:
        // with lo's alone every daemon fails ('Unable to resolve "(null)"'). A second
        // loopback address on lo satisfies it; nothing leaves loopback.
        let lo = Command::new("ip")
            .args(["-o", "-4", "addr", "show", "dev", "lo"])
            .output()
            .expect("ip (iproute2)");
        if !String::from_utf8_lossy(&lo.stdout).contains(" 127.0.0.2/") {
            let st = Command::new("ip")
                .args(["addr", "add", "127.0.0.2/32", "dev", "lo"])
                .status()
                .expect("ip (iproute2)");
            assert!(st.success(), "ip addr add 127.0.0.2/32 dev lo failed");
        }

        let dir = cluster_dir(name);
        if dir.exists() {
            std::fs::remove_dir_all(&dir).expect("removing an old cluster folder");
        }
        for sub in ["state", "spool", "log", "munge"] {
            std::fs::create_dir_all(dir.join(sub)).expect("cluster folder");
        }
        // munged refuses a socket folder that others can't enter (0700) or can write.
        for d in [dir.clone(), dir.join("munge")] {
            std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o755))
                .expect("chmod 0755");
        }
        // A munge key is random bytes (mungekey writes 1024), readable by root only.
        let key = dir.join("munge.key");
        let mut bytes = vec![0u8; 1024];
        std::io::Read::read_exact(
            &mut std::fs::File::open("/dev/urandom").expect("/dev/urandom"),
            &mut bytes,
        )
        .expect("/dev/urandom");
        std::fs::write(&key, &bytes).expect("munge key");
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).expect("chmod 0600");

        let socket = dir.join("munge/munge.socket.2");
        let slurmd = program("slurmd");
        let topology = node_topology(&slurmd);
        let cpus = topology
            .split_whitespace()
            .find_map(|f| f.strip_prefix("CPUs="))
            .and_then(|v| v.parse().ok())
            .unwrap_or(1);
        let conf = dir.join("slurm.conf");
        std::fs::write(&conf, slurm_conf(&dir, &socket, &topology)).expect("slurm.conf");

        let t0 = Instant::now();
        let mut cluster = Cluster {
            dir: dir.clone(),
            conf: conf.clone(),
            daemons: Vec::new(),
            cpus,
            started_in: Duration::ZERO,
        };
        let mut munged = Command::new(program("munged"));
        munged
            .arg("-F")
            .arg(arg("--socket=", &socket))
            .arg(arg("--key-file=", &key))
            .arg(arg("--pid-file=", &dir.join("munged.pid")))
            .arg(arg("--seed-file=", &dir.join("munge.seed")));
        cluster.daemons.push(Daemon::spawn(
            "munged",
            &mut munged,
            &dir,
            dir.join("munged.pid"),
            None, // in the foreground it logs to stderr
        ));
        cluster.wait_until("munged's socket", || socket.exists());

        let mut ctld = Command::new(program("slurmctld"));
        ctld.args(["-D", "-c", "-f"])
            .arg(&conf)
            .env("SLURM_CONF", &conf);
        cluster.daemons.push(Daemon::spawn(
            "slurmctld",
            &mut ctld,
            &dir,
            dir.join("slurmctld.pid"),
            Some(dir.join("log/slurmctld.log")),
        ));
        let mut d = Command::new(&slurmd);
        d.args(["-D", "-N", "localhost", "-f"])
            .arg(&conf)
            .env("SLURM_CONF", &conf);
        cluster.daemons.push(Daemon::spawn(
            "slurmd",
            &mut d,
            &dir,
            dir.join("slurmd.pid"),
            Some(dir.join("log/slurmd.log")),
        ));

        let mut last = String::new();
        cluster.wait_until("the node to be idle (sinfo -h -N -o %T)", || {
            let o = cluster_output(&conf, "sinfo", &["-h", "-N", "-o", "%T"]);
            last = String::from_utf8_lossy(&o.stdout).trim().to_string();
            last == "idle"
        });
        cluster.started_in = t0.elapsed();
        eprintln!(
            "slurm: node idle {:.2} s after munged started ({cpus} CPUs, {})",
            cluster.started_in.as_secs_f64(),
            dir.display()
        );
        cluster
    }

    /// Polls `done` every 0.1 s until it holds; fails with the daemons' logs if a daemon
    /// exits or [`START_TIMEOUT`] passes first.
    fn wait_until(&mut self, what: &str, mut done: impl FnMut() -> bool) {
        let deadline = Instant::now() + START_TIMEOUT;
        loop {
            if done() {
                return;
            }
            let exited = self
                .daemons
                .iter_mut()
                .find_map(|d| (!d.running()).then_some(d.name));
            if let Some(name) = exited {
                self.fail(&format!("{name} exited while waiting for {what}"));
            }
            if Instant::now() > deadline {
                self.fail(&format!(
                    "timed out after {START_TIMEOUT:?} waiting for {what}"
                ));
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Fails the test with `why` and the tails of every daemon's log.
    pub fn fail(&self, why: &str) -> ! {
        panic!(
            "{why}\n(cluster folder kept: {})\n{}",
            self.dir.display(),
            self.log_tails()
        )
    }

    /// The last lines of each daemon's log and output.
    pub fn log_tails(&self) -> String {
        self.daemons.iter().map(Daemon::tails).collect()
    }

    /// The cluster's temporary folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The slurm.conf that every command must use (`SLURM_CONF`).
    pub fn conf(&self) -> &Path {
        &self.conf
    }

    /// The node's CPUs (how many one-CPU tasks run at once).
    pub fn cpus(&self) -> u32 {
        self.cpus
    }

    /// A command that talks to this cluster: `SLURM_CONF` names its slurm.conf (and
    /// sbatch's default `--export=ALL` hands it, with the rest of the environment, to jobs).
    pub fn command(&self, program: impl AsRef<OsStr>) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    /// `sbatch --parsable ARGS`: the job's id. Fails the test if sbatch refuses.
    pub fn submit(&self, args: &[&str]) -> String {
        let o = cluster_output(&self.conf, "sbatch", &[&["--parsable"], args].concat());
        if !o.status.success() {
            self.fail(&format!(
                "sbatch {args:?} failed: {}",
                String::from_utf8_lossy(&o.stderr)
            ));
        }
        // --parsable prints "ID" or "ID;CLUSTER".
        let out = String::from_utf8_lossy(&o.stdout);
        let id = out.trim().split(';').next().unwrap_or_default().to_string();
        if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
            self.fail(&format!("sbatch {args:?} printed no job id: {out:?}"));
        }
        id
    }

    /// Waits until none of `job_ids` (jobs or arrays) is pending or running, polling
    /// `squeue` every 0.25 s; fails the test with the daemons' logs after `timeout`.
    pub fn wait_for(&self, job_ids: &[&str], timeout: Duration) {
        let list = job_ids.join(",");
        let deadline = Instant::now() + timeout;
        loop {
            let o = cluster_output(&self.conf, "squeue", &["-h", "-j", &list, "-o", "%i %T"]);
            if o.status.success() && o.stdout.iter().all(u8::is_ascii_whitespace) {
                return;
            }
            if Instant::now() > deadline {
                let mut why = format!(
                    "jobs {list} not done after {timeout:?}; squeue said:\n{}{}",
                    String::from_utf8_lossy(&o.stdout),
                    String::from_utf8_lossy(&o.stderr)
                );
                for id in job_ids {
                    for j in self.jobs(id) {
                        let _ = writeln!(why, "{}", j.raw);
                    }
                }
                self.fail(&why);
            }
            std::thread::sleep(POLL);
        }
    }

    /// `scontrol -o show job ID`: one [`Job`] per line (one per task of an array), empty
    /// once Slurm has forgotten the job (`MinJobAge`, 300 s here).
    pub fn jobs(&self, id: &str) -> Vec<Job> {
        let o = cluster_output(&self.conf, "scontrol", &["-o", "show", "job", id]);
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter(|l| l.starts_with("JobId="))
            .map(|line| {
                let mut fields = BTreeMap::new();
                for (k, v) in line.split_whitespace().filter_map(|f| f.split_once('=')) {
                    fields.entry(k).or_insert(v);
                }
                let get = |k: &str| fields.get(k).copied().unwrap_or_default().to_string();
                Job {
                    id: get("JobId"),
                    array_task: fields.get("ArrayTaskId").and_then(|v| v.parse().ok()),
                    state: get("JobState"),
                    exit_code: get("ExitCode"),
                    reason: get("Reason"),
                    raw: line.to_string(),
                }
            })
            .collect()
    }

    /// How many slurmstepd sockets the spool folder holds (one per live job step).
    fn step_sockets(&self) -> usize {
        use std::os::unix::fs::FileTypeExt;
        std::fs::read_dir(self.dir.join("spool")).map_or(0, |r| {
            r.filter_map(Result::ok)
                .filter(|e| e.file_type().is_ok_and(|t| t.is_socket()))
                .count()
        })
    }

    /// Cancels what is still queued or running, and waits (10 s at most) for it to end.
    fn cancel_all(&self) {
        let o = cluster_output(&self.conf, "squeue", &["-h", "-o", "%A"]);
        let ids: Vec<String> = String::from_utf8_lossy(&o.stdout)
            .split_whitespace()
            .map(String::from)
            .collect();
        if ids.is_empty() {
            return;
        }
        eprintln!("slurm: cancelling jobs still queued or running: {ids:?}");
        let _ = cluster_output(
            &self.conf,
            "scancel",
            &ids.iter().map(String::as_str).collect::<Vec<_>>(),
        );
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            let o = cluster_output(&self.conf, "squeue", &["-h", "-o", "%A"]);
            if !o.status.success() || o.stdout.iter().all(u8::is_ascii_whitespace) {
                return;
            }
            std::thread::sleep(POLL);
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let ctld_up = self
            .daemons
            .iter_mut()
            .any(|d| d.name == "slurmctld" && d.running());
        if ctld_up {
            self.cancel_all();
        }
        // Each job step's slurmstepd (not this process's child) holds a socket in the spool
        // folder until it exits: give the last ones time to finish before slurmd stops.
        let deadline = Instant::now() + STOP_TIMEOUT;
        while self.step_sockets() > 0 && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
        for d in self.daemons.iter_mut().rev() {
            d.stop();
        }
        if std::thread::panicking() {
            eprintln!(
                "slurm: cluster folder kept for inspection: {}",
                self.dir.display()
            );
        } else {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// `--flag=PATH` as one argument.
fn arg(flag: &str, path: &Path) -> std::ffi::OsString {
    let mut s = std::ffi::OsString::from(flag);
    s.push(path);
    s
}

/// Runs one of Slurm's client programs against the cluster's slurm.conf.
fn cluster_output(conf: &Path, name: &str, args: &[&str]) -> Output {
    Command::new(program(name))
        .args(args)
        .env("SLURM_CONF", conf)
        .stdin(Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The configuration checked on these machines: one node `localhost` on 127.0.0.1, root as
/// Slurm's user, munge with its socket in `dir`, no cgroups, no accounting, and no delay
/// before scheduling a batch job.
fn slurm_conf(dir: &Path, munge_socket: &Path, topology: &str) -> String {
    let d = dir.display();
    format!(
        "# Written by tests/slurm/mod.rs for one test's cluster.
ClusterName=lunardusttest
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={socket}
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/log/slurmctld.log
SlurmdLogFile={d}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0
ReturnToService=2
MinJobAge=300
KillWait=5
MailProg=/bin/true
NodeName=localhost NodeAddr=127.0.0.1 {topology} RealMemory=1000 State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
",
        socket = munge_socket.display(),
    )
}
