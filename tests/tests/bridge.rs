//! A run across hosts, for real: two fleet domains on this machine (`FLEET_DOMAIN`: each its
//! own shared-memory files and registry, so neither sees the other's bus) joined only by
//! `fleet bridge` over Zenoh on the loopback interface, and, where the tests run as root,
//! between two network namespaces joined by a veth pair.

use std::io::Read;
use std::process::{Child, Command, Stdio};
use std::time::Duration;
use tests::{fleet_exe, run_id, shared_memory_files, test_dir, Watchdog};

/// One real-time split run at a time: two at once on two cores are not what either measures.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A free TCP port on the loopback interface (bound, then released for the bridge).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("the loopback interface takes a listener")
}

/// `fleet run four_agents` in domain `domain` with `extra`, inside network namespace `netns`
/// if given.
fn start_in(
    netns: Option<&str>,
    domain: &str,
    id: &str,
    out: &std::path::Path,
    extra: &[&str],
) -> Child {
    let mut command = match netns {
        Some(ns) => {
            let mut c = Command::new("ip");
            c.args(["netns", "exec", ns]).arg(fleet_exe());
            c
        }
        None => Command::new(fleet_exe()),
    };
    command
        .env("FLEET_DOMAIN", domain)
        .args([
            "run",
            "four_agents",
            "--clock",
            "realtime",
            "--progress",
            "off",
        ])
        .args(["--run-id", id, "--out"])
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("fleet starts")
}

/// Waits (at most two minutes) for `child`: its exit code and its output.
fn finish(mut child: Child) -> (Option<i32>, String) {
    let watchdog = Watchdog::new(&child, Duration::from_secs(120));
    let (mut out, mut err) = (String::new(), String::new());
    if let Some(s) = child.stdout.as_mut() {
        let _ = s.read_to_string(&mut out);
    }
    if let Some(s) = child.stderr.as_mut() {
        let _ = s.read_to_string(&mut err);
    }
    let status = child.wait().expect("the run ends");
    assert!(!watchdog.fired(), "it hung:\n{out}\n{err}");
    (
        status.code(),
        format!("--- stdout\n{out}\n--- stderr\n{err}"),
    )
}

/// No shared-memory file of run `id` in domain `domain` is left.
fn assert_no_files(domain: &str, id: &str) {
    let left = shared_memory_files(&format!("fleet{domain}_{id}_"));
    assert!(left.is_empty(), "domain {domain} left {left:?}");
}

/// A split `four_agents` for `test`: domain b (agents 3 and 4, no world, no monitor) started
/// first, since its agents wait for the world's states, then domain a (the world, the monitor,
/// agents 1 and 2, and `base_extra`), joined by a bridge on a free loopback port. The run's
/// directory (`a/` and `b/` in it), id, and the two launchers, a's first.
fn start_split(test: &str, base_extra: &[&str]) -> (std::path::PathBuf, String, Child, Child) {
    start_split_with(test, base_extra, &[])
}

/// [`start_split`] with `remote_extra` for domain b too.
fn start_split_with(
    test: &str,
    base_extra: &[&str],
    remote_extra: &[&str],
) -> (std::path::PathBuf, String, Child, Child) {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    start_split_between(test, &endpoint, [None, None], base_extra, remote_extra)
}

/// [`start_split_with`] on Zenoh endpoint `endpoint`, the world's side (a) and the robots'
/// side (b) inside network namespaces `netns` where given.
fn start_split_between(
    test: &str,
    endpoint: &str,
    netns: [Option<&str>; 2],
    base_extra: &[&str],
    remote_extra: &[&str],
) -> (std::path::PathBuf, String, Child, Child) {
    let dir = test_dir(test);
    let id = run_id(test);
    let connect = format!("connect={endpoint}");
    let mut remote_args = vec![
        "--agents",
        "3,4",
        "--no-world",
        "--no-monitor",
        "--bridge",
        connect.as_str(),
    ];
    remote_args.extend_from_slice(remote_extra);
    let remote = start_in(netns[1], "b", &id, &dir.join("b"), &remote_args);
    let listen = format!("listen={endpoint}");
    let mut extra = vec!["--agents", "1,2", "--bridge", listen.as_str()];
    extra.extend_from_slice(base_extra);
    let base = start_in(netns[0], "a", &id, &dir.join("a"), &extra);
    (dir, id, base, remote)
}

/// Waits for both halves of a split run: both exit 0, and the monitor on the world's side (in
/// `dir/a`) saw every car home, the remote ones through the bridge, with no collision. Its
/// report and transcript.
fn both_done_every_car_home(
    base: Child,
    remote: Child,
    dir: &std::path::Path,
) -> (serde_json::Value, String) {
    let (code, transcript) = finish(base);
    let (remote_code, remote_transcript) = finish(remote);
    assert_eq!(code, Some(0), "the world's side:\n{transcript}");
    assert_eq!(
        remote_code,
        Some(0),
        "the robots' side:\n{remote_transcript}"
    );
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("a").join("report.json")).expect("a report"),
    )
    .expect("json");
    assert_eq!(report["summary"]["agents_at_goal"], 4, "{transcript}");
    assert_eq!(report["summary"]["collisions"], 0, "{transcript}");
    (report, transcript)
}

#[test]
fn four_agents_split_two_and_two_across_two_domains_brings_every_car_home() {
    let _alone = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (dir, id, base, remote) = start_split("bridgesplit", &[]);
    let (report, transcript) = both_done_every_car_home(base, remote, &dir);
    // On one host this run tracks within a millimetre; the bound leaves room for a loaded
    // machine running debug builds.
    let tracking = report["max_tracking_error"]["distance"]
        .as_f64()
        .expect("tracking");
    assert!(
        tracking < 0.02,
        "tracking error {tracking} m:\n{transcript}"
    );
    // What crossed: the remote host took the world's states and gave back its agents' commands.
    let bridged: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("b").join("bridge.json")).expect("the bridge's figures"),
    )
    .expect("json");
    let counts = &bridged["counts"]["by_kind"];
    assert!(
        counts["in"]["state"]["messages"].as_u64().unwrap_or(0) > 100,
        "{bridged}"
    );
    assert!(
        counts["out"]["command"]["messages"].as_u64().unwrap_or(0) > 100,
        "{bridged}"
    );
    // Nothing brought in went back out.
    assert_eq!(
        counts["out"]["state"]["messages"].as_u64().unwrap_or(0),
        0,
        "{bridged}"
    );
    assert_no_files("a", &id);
    assert_no_files("b", &id);
}

#[test]
fn four_agents_split_with_trajectories_delayed_200_ms_each_way_still_brings_every_car_home() {
    let _alone = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let delayed = [
        "--bridge",
        "delay=200,20",
        "--bridge",
        "delay-topics=trajectory",
    ];
    let (dir, id, base, remote) = start_split_with("bridgedelay", &delayed, &delayed);
    let (report, transcript) = both_done_every_car_home(base, remote, &dir);
    let closest = report["min_separation"]["distance"]
        .as_f64()
        .expect("a separation");
    assert!(closest > 0.0, "{transcript}");
    // Both bridges held what crossed.
    for side in ["a", "b"] {
        let log = std::fs::read_to_string(dir.join(side).join("logs").join("bridge.log"))
            .expect("a bridge log");
        assert!(
            log.contains("delaying trajectory from other hosts by 200ms plus up to 20ms"),
            "{side}:\n{log}"
        );
    }
    assert_no_files("a", &id);
    assert_no_files("b", &id);
}

/// The pid of run `id`'s bridge started with `flag` (`--connect` or `--listen`).
fn bridge_pid(id: &str, flag: &str) -> Option<i32> {
    tests::processes_of(id)
        .into_iter()
        .find(|(_, cmd)| cmd.contains(" bridge ") && cmd.contains(flag))
        .map(|(pid, _)| pid)
}

#[test]
fn a_host_whose_bridge_is_killed_stops_and_the_other_declares_its_agents_dead() {
    let _alone = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (dir, id, base, remote) = start_split("bridgekill", &["--agent-timeout", "2"]);
    // Mid-run: once agent 3 has heard agent 1's trajectory, which only the bridge carries.
    let log = dir.join("b").join("logs").join("agent-3.log");
    let heard =
        || std::fs::read_to_string(&log).is_ok_and(|t| t.contains("first trajectory heard"));
    let started = std::time::Instant::now();
    while !heard() {
        assert!(
            started.elapsed() < Duration::from_secs(90),
            "agent 3 never heard another agent through the bridge"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let pid = bridge_pid(&id, "--connect").expect("the robots' host runs a bridge");
    // SAFETY: signals a process this test started (through its launcher).
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let (remote_code, remote_transcript) = finish(remote);
    let (code, transcript) = finish(base);
    // The robots' host stops its part rather than wait for states for ever.
    assert_ne!(remote_code, Some(0), "{remote_transcript}");
    assert!(
        remote_transcript.contains("bridge crashed"),
        "{remote_transcript}"
    );
    // The world's host declares the silent agents dead and finishes the run with the others.
    assert_eq!(code, Some(4), "{transcript}");
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("a").join("report.json")).expect("a report"),
    )
    .expect("json");
    let dead: Vec<u64> = report["dead_agents"]
        .as_array()
        .map(|a| a.iter().filter_map(|v| v.as_u64()).collect())
        .unwrap_or_default();
    assert_eq!(dead, vec![3, 4], "{transcript}");
    assert_eq!(report["summary"]["collisions"], 0, "{transcript}");
    assert_no_files("a", &id);
    assert_no_files("b", &id);
}

/// Two network namespaces joined by a veth pair, `10.231.0.1/24` in the first and
/// `10.231.0.2/24` in the second, and nothing else: removed (with the pair) when dropped,
/// and before they are made, should an earlier run have been killed with them in place.
struct Namespaces([&'static str; 2]);

impl Namespaces {
    const NAMES: [&'static str; 2] = ["fleettest_a", "fleettest_b"];
    const ADDRESSES: [&'static str; 2] = ["10.231.0.1", "10.231.0.2"];

    fn ip(args: &[&str]) -> Result<(), String> {
        let out = Command::new("ip")
            .args(args)
            .output()
            .map_err(|e| format!("ip {args:?}: {e}"))?;
        if out.status.success() {
            Ok(())
        } else {
            Err(format!(
                "ip {args:?}: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ))
        }
    }

    fn remove() {
        for ns in Self::NAMES {
            // Absent is fine: nothing to remove.
            let _ = Self::ip(&["netns", "del", ns]);
        }
    }

    fn make() -> Result<Self, String> {
        Self::remove();
        let made = Self(Self::NAMES);
        let [a, b] = Self::NAMES;
        for ns in Self::NAMES {
            Self::ip(&["netns", "add", ns])?;
            Self::ip(&["-n", ns, "link", "set", "lo", "up"])?;
        }
        Self::ip(&[
            "link",
            "add",
            "fleetveth_a",
            "netns",
            a,
            "type",
            "veth",
            "peer",
            "name",
            "fleetveth_b",
            "netns",
            b,
        ])?;
        for (i, ns) in Self::NAMES.iter().enumerate() {
            let dev = ["fleetveth_a", "fleetveth_b"][i];
            let addr = format!("{}/24", Self::ADDRESSES[i]);
            Self::ip(&["-n", ns, "addr", "add", &addr, "dev", dev])?;
            Self::ip(&["-n", ns, "link", "set", dev, "up"])?;
        }
        Ok(made)
    }
}

impl Drop for Namespaces {
    fn drop(&mut self) {
        Self::remove();
    }
}

#[test]
fn four_agents_split_between_two_network_namespaces_brings_every_car_home() {
    // SAFETY: geteuid reads an integer.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("not root: the network-namespace run needs root (CI runs it)");
        return;
    }
    let _alone = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let namespaces = Namespaces::make().expect("root can make network namespaces");
    let [ns_a, ns_b] = namespaces.0;
    // Reachable only inside the namespaces: the first one's veth address.
    let endpoint = format!("tcp/{}:7447", Namespaces::ADDRESSES[0]);
    let (dir, id, base, remote) =
        start_split_between("bridgenetns", &endpoint, [Some(ns_a), Some(ns_b)], &[], &[]);
    both_done_every_car_home(base, remote, &dir);
    assert_no_files("a", &id);
    assert_no_files("b", &id);
    drop(namespaces);
    assert!(
        Namespaces::NAMES
            .iter()
            .all(|ns| !std::path::Path::new("/run/netns").join(ns).exists()),
        "the namespaces are removed"
    );
}
