//! `fleet bridge`: one run's iceoryx2 topics on this host, joined to Zenoh and back, so the
//! agents, the world (or the robots' drivers) and the monitor of a run can sit on different
//! computers.
//!
//! Every service of the contract is carried as itself: the Zenoh key is the service name
//! (`fleet/<run-id>/robot/3/state`), the payload the message's exact bytes (nothing is
//! re-encoded, so any Zenoh client can read them against the documented layouts). Direction
//! needs no configuration: what a process on this host publishes goes out; what arrives from
//! another host is validated and published here, header and all, and never sent back (the
//! bridge's taps skip its own feeds' samples; its Zenoh subscriber takes remote samples only).
//! Each sample is published before its event service is notified, as every fleet publisher does.
//!
//! Two threads, because iceoryx2 ports stay on the thread that made them: `out` sleeps on the
//! taps' listeners and puts to Zenoh; `in` waits on the Zenoh subscriber and publishes. The
//! bridge stops a second after the run's clock says the run is over (from either side, so the
//! last states and truth still cross), or on SIGINT/SIGTERM, and logs what it forwarded.

pub mod cli;
pub mod counts;
pub mod delay;
pub mod link;
pub mod topics;

use counts::{Counts, Direction};
use delay::DelayLine;
use ipc_types::bus::{Bus, WaitOutcome, Wakeable};
use ipc_types::gaps::SequenceGaps;
use ipc_types::names::RunId;
use ipc_types::relay::FeedId;
use std::borrow::Cow;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};
use topics::{services, Taken, TopicKind};
use zenoh::Wait;

/// How long the bridge goes on forwarding after the run's end, so the last tick's messages
/// (published after the clock that says it is the last) still cross.
const LINGER: Duration = Duration::from_secs(1);

/// How often the threads look up from waiting (for the end, a signal, the log).
const POLL: Duration = Duration::from_millis(100);

/// How often the bridge logs its rates.
const LOG_EVERY: Duration = Duration::from_secs(5);

/// The attachment that marks a last sample sent again for a host that joined late.
const REPLAY: &str = "replay";

/// When, after a host joined, the last samples are sent to it.
const REPLAY_AFTER: [Duration; 2] = [Duration::from_millis(500), Duration::from_secs(2)];

/// Samples waiting between the Zenoh subscriber and the `in` thread.
const INBOUND_QUEUE: usize = 4096;

/// What the bridge needs to know.
#[derive(Debug, Clone)]
pub struct BridgeOptions {
    /// The run.
    pub run: RunId,
    /// The robots of its scenario (they name its services).
    pub ids: Vec<u32>,
    /// How to join Zenoh.
    pub link: link::LinkOptions,
    /// A delay to add to what arrives from other hosts (tests and measurements).
    pub inject_delay: Option<delay::InjectedDelay>,
}

/// Why the bridge failed.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The Zenoh configuration.
    #[error(transparent)]
    Link(#[from] link::LinkError),
    /// Zenoh refused to open or declare.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// The local bus.
    #[error(transparent)]
    Bus(#[from] ipc_types::BusError),
    /// A thread panicked.
    #[error("the bridge's {0} thread panicked")]
    Panicked(&'static str),
}

/// What the bridge did, both ways.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BridgeReport {
    /// Seconds it ran.
    pub seconds: f64,
    /// Whether it stopped because the run ended (else: a signal).
    pub run_ended: bool,
    /// Per direction and topic kind.
    pub counts: Counts,
}

fn zenoh_err(e: impl std::fmt::Display) -> BridgeError {
    BridgeError::Zenoh(e.to_string())
}

/// Runs the bridge until the run ends or a signal stops it.
pub fn run(options: &BridgeOptions) -> Result<BridgeReport, BridgeError> {
    let config = options.link.zenoh_config()?;
    let session = zenoh::open(config).wait().map_err(zenoh_err)?;
    let started = Instant::now();
    let counts = Arc::new(Mutex::new(Counts::default()));
    let stop = Arc::new(AtomicBool::new(false));
    let ended = Arc::new(Mutex::new(None::<Instant>));
    let table = services(&options.run, &options.ids);

    // `in` first: its feeds' ids are what `out` must skip.
    let (ids_tx, ids_rx) = mpsc::channel::<Result<Vec<FeedId>, String>>();
    let inbound = {
        let session = session.clone();
        let options = options.clone();
        let table = table.clone();
        let counts = counts.clone();
        let stop = stop.clone();
        let ended = ended.clone();
        std::thread::Builder::new()
            .name("bridge-in".into())
            .spawn(move || inbound(&session, &options, &table, &ids_tx, &counts, &stop, &ended))
            .map_err(|e| BridgeError::Zenoh(format!("cannot start a thread: {e}")))?
    };
    let feeds = match ids_rx.recv() {
        Ok(Ok(ids)) => ids,
        Ok(Err(e)) => return Err(BridgeError::Zenoh(e)),
        Err(_) => return Err(BridgeError::Panicked("in")),
    };
    let outcome = outbound(&session, options, &table, &feeds, &counts, &stop, &ended);
    stop.store(true, Ordering::SeqCst);
    let inbound = inbound.join().map_err(|_| BridgeError::Panicked("in"))?;
    let _ = session.close().wait();
    outcome?;
    inbound?;
    let counts = counts.lock().map(|c| c.clone()).unwrap_or_default();
    let run_ended = ended.lock().map(|e| e.is_some()).unwrap_or(false);
    Ok(BridgeReport {
        seconds: started.elapsed().as_secs_f64(),
        run_ended,
        counts,
    })
}

/// Marks the run as ended (the first time) and says whether the linger after it is over.
fn past_end(ended: &Mutex<Option<Instant>>, now_ends: bool) -> bool {
    let Ok(mut e) = ended.lock() else {
        return true;
    };
    if now_ends && e.is_none() {
        *e = Some(Instant::now());
        tracing::info!("the run is over: forwarding for {LINGER:?} more");
    }
    e.is_some_and(|t| t.elapsed() >= LINGER)
}

/// This host's samples to Zenoh.
fn outbound(
    session: &zenoh::Session,
    options: &BridgeOptions,
    table: &[(String, TopicKind)],
    feeds: &[FeedId],
    counts: &Mutex<Counts>,
    stop: &AtomicBool,
    ended: &Mutex<Option<Instant>>,
) -> Result<(), BridgeError> {
    let bus = Bus::open(&options.run, options.ids.len(), "bridge-out")?;
    let mut taps = Vec::with_capacity(table.len());
    let mut publishers = Vec::with_capacity(table.len());
    for (service, kind) in table {
        taps.push(topics::tap(&bus, service, *kind)?);
        // Nothing is dropped on the way: a full link holds this thread back (the bus's own
        // buffers then drop their oldest samples, as they do for any slow reader), and a lost
        // link leaves no subscriber to wait for. Not express: a tick's burst of states then
        // leaves in a few batches rather than one write (and one wake-up on the far side) each,
        // which at 16 agents is what the last of them waited for.
        publishers.push(
            session
                .declare_publisher(service.clone())
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .priority(kind.priority())
                .express(false)
                .wait()
                .map_err(zenoh_err)?,
        );
    }
    let wakeables: Vec<&dyn Wakeable> = taps.iter().map(|t| t.wakeable()).collect();
    let waiter = bus.waiter(&wakeables)?;
    tracing::info!(services = table.len(), "bridge ready");
    // The launcher waits for this line before it starts the run's other processes.
    println!("ready");
    // Each service's last sample, sent again to a host that joins later: what iceoryx2's
    // history of one gives a late subscriber on this host (an agent's hello, the latest
    // trajectory), a late host gets too.
    let mut last: Vec<Option<Vec<u8>>> = vec![None; table.len()];
    let mut peers = 0usize;
    let mut replays: Vec<Instant> = Vec::new();
    let mut looked = Instant::now();
    let mut logged = Instant::now();
    let every: Vec<usize> = (0..taps.len()).collect();
    let mut woken = Vec::with_capacity(taps.len());
    // The first pass, and every pass after a wait that timed out, drains every tap (a sample
    // published before its tap existed wakes nothing); a pass after a notification drains only
    // the taps it came from, since a burst of states wakes it several times and 16 agents have
    // a hundred taps.
    let mut full_scan = true;
    loop {
        if looked.elapsed() >= POLL {
            looked = Instant::now();
            let now = session.info().peers_zid().wait().count();
            if now > peers {
                // The link is up before the new host's subscriptions have reached this one, and
                // a sample sent to no subscriber is gone: send the last ones when they should
                // have, and once more later (a host takes each at most once).
                replays.extend(REPLAY_AFTER.iter().map(|d| looked + *d));
            }
            peers = now;
            let due = replays.len();
            replays.retain(|t| *t > looked);
            if replays.len() < due {
                let mut sent = 0;
                for (i, bytes) in last.iter().enumerate() {
                    if let Some(bytes) = bytes {
                        if publishers[i]
                            .put(bytes.clone())
                            .attachment(REPLAY)
                            .wait()
                            .is_ok()
                        {
                            sent += 1;
                        }
                    }
                }
                tracing::info!(
                    peers = now,
                    "a host joined: sent it the last sample of {sent} services"
                );
            }
        }
        let mut ends = false;
        let scanned = if full_scan { &every[..] } else { &woken[..] };
        for &i in scanned {
            let (tap, kind) = (&taps[i], table[i].1);
            while let Some(taken) = tap.take(&options.ids, feeds) {
                let mut c = counts.lock().map_err(|_| BridgeError::Panicked("out"))?;
                match taken {
                    Taken::Local(bytes) => {
                        if kind == TopicKind::Clock {
                            ends |= ipc_types::wire::from_bytes::<ipc_types::ClockTick>(&bytes)
                                .ok()
                                .and_then(|c| c.phase())
                                .is_some_and(|p| p.is_end());
                        }
                        let n = bytes.len();
                        last[i] = Some(bytes.clone());
                        match publishers[i].put(bytes).wait() {
                            Ok(()) => c.sent(Direction::Out, kind, n),
                            Err(e) => {
                                c.failed(Direction::Out, kind);
                                tracing::warn!("cannot put {}: {e}", table[i].0);
                            }
                        }
                    }
                    Taken::Invalid => c.invalid(Direction::Out, kind),
                    Taken::Echo => c.echo(kind),
                }
            }
        }
        if logged.elapsed() >= LOG_EVERY {
            logged = Instant::now();
            if let Ok(mut c) = counts.lock() {
                tracing::info!("{}", c.rates_line());
            }
        }
        if stop.load(Ordering::SeqCst) || past_end(ended, ends) {
            return Ok(());
        }
        match waiter.wait_noting(POLL, &mut woken)? {
            WaitOutcome::Terminate => return Ok(()),
            WaitOutcome::Notified => full_scan = false,
            WaitOutcome::Timeout => full_scan = true,
        }
    }
}

/// Other hosts' samples, validated, to this host's bus.
fn inbound(
    session: &zenoh::Session,
    options: &BridgeOptions,
    table: &[(String, TopicKind)],
    ids_tx: &mpsc::Sender<Result<Vec<FeedId>, String>>,
    counts: &Mutex<Counts>,
    stop: &AtomicBool,
    ended: &Mutex<Option<Instant>>,
) -> Result<(), BridgeError> {
    let setup = || -> Result<_, BridgeError> {
        let bus = Bus::open(&options.run, options.ids.len(), "bridge-in")?;
        let mut feeds = Vec::with_capacity(table.len());
        for (service, kind) in table {
            feeds.push(topics::feed(&bus, service, *kind)?);
        }
        let subscriber = session
            .declare_subscriber(format!("fleet/{}/**", options.run))
            .allowed_origin(zenoh::sample::Locality::Remote)
            .with(zenoh::handlers::FifoChannel::new(INBOUND_QUEUE))
            .wait()
            .map_err(zenoh_err)?;
        Ok((bus, feeds, subscriber))
    };
    let (_bus, feeds, subscriber) = match setup() {
        Ok(s) => s,
        Err(e) => {
            let _ = ids_tx.send(Err(e.to_string()));
            return Err(e);
        }
    };
    let _ = ids_tx.send(Ok(feeds.iter().map(|f| f.id()).collect()));
    let index: HashMap<&str, usize> = table
        .iter()
        .enumerate()
        .map(|(i, (s, _))| (s.as_str(), i))
        .collect();
    let mut to_bus = ToBus {
        options,
        table,
        feeds,
        gaps: table.iter().map(|_| SequenceGaps::new()).collect(),
        counts,
        ended,
    };
    let mut held = options
        .inject_delay
        .clone()
        .map(DelayLine::<Arrived<'static>>::new);
    if let Some(line) = &held {
        let d = line.delay();
        tracing::info!(
            "delaying {} from other hosts by {:?} plus up to {:?} (--inject-delay)",
            d.topics.as_ref().map_or("every topic".to_string(), |k| {
                k.iter().map(|k| k.name()).collect::<Vec<_>>().join(", ")
            }),
            d.base,
            d.jitter
        );
    }
    loop {
        if stop.load(Ordering::SeqCst) {
            return Ok(());
        }
        if let Some(line) = held.as_mut() {
            while let Some(arrived) = line.pop_due(Instant::now()) {
                to_bus.deliver(arrived)?;
            }
        }
        let wait = held
            .as_ref()
            .and_then(DelayLine::next_due)
            .map_or(POLL, |due| {
                due.saturating_duration_since(Instant::now()).min(POLL)
            });
        let sample = match subscriber.recv_timeout(wait) {
            Ok(Some(sample)) => sample,
            Ok(None) => {
                if past_end(ended, false) && held.as_ref().is_none_or(DelayLine::is_empty) {
                    stop.store(true, Ordering::SeqCst);
                }
                continue;
            }
            Err(_) => return Ok(()),
        };
        let key = sample.key_expr().as_str();
        let Some(&i) = index.get(key) else {
            tracing::warn!("a sample on {key}, not a service of this run's contract: skipped");
            continue;
        };
        let arrived = Arrived {
            service: i,
            bytes: sample.payload().to_bytes(),
            replay: sample.attachment().is_some(),
        };
        match held.as_mut() {
            Some(line) if line.delay().applies_to(table[i].1) => {
                // Held: a copy of its own, since the sample goes now.
                let owned = Arrived {
                    service: arrived.service,
                    bytes: Cow::Owned(arrived.bytes.into_owned()),
                    replay: arrived.replay,
                };
                line.push(Instant::now(), owned);
            }
            _ => to_bus.deliver(arrived)?,
        }
    }
}

/// A sample from another host, on its way to this host's bus.
struct Arrived<'a> {
    service: usize,
    bytes: Cow<'a, [u8]>,
    replay: bool,
}

/// Where samples from other hosts go: this host's bus.
struct ToBus<'a> {
    options: &'a BridgeOptions,
    table: &'a [(String, TopicKind)],
    feeds: Vec<Box<dyn topics::RemoteSide>>,
    /// Each service's sequence numbers per sender, to count what the link lost.
    gaps: Vec<SequenceGaps>,
    counts: &'a Mutex<Counts>,
    ended: &'a Mutex<Option<Instant>>,
}

impl ToBus<'_> {
    /// Validates and publishes one sample from another host, counting it.
    fn deliver(&mut self, arrived: Arrived<'_>) -> Result<(), BridgeError> {
        let Arrived {
            service: i,
            bytes,
            replay,
        } = arrived;
        let Self {
            options,
            table,
            feeds,
            gaps,
            counts,
            ended,
        } = self;
        let (key, kind) = (&table[i].0, table[i].1);
        if replay {
            // A last sample sent again for a host that joined: new here only if this host has
            // not had it (or a later one of the same sender) already.
            let seen =
                ipc_types::wire::header(&bytes).is_some_and(|h| gaps[i].seen(h.sender, h.seq));
            if seen {
                return Ok(());
            }
        }
        let mut c = counts.lock().map_err(|_| BridgeError::Panicked("in"))?;
        match feeds[i].forward(&bytes, &options.ids) {
            Ok(f) => {
                tracing::trace!(key, sender = f.sender, seq = f.seq, "forwarded in");
                c.sent(Direction::In, kind, bytes.len());
                if let Some(gap) = gaps[i].observe(f.sender, f.seq) {
                    c.lost(kind, gap.missing());
                }
                if f.ends_run {
                    drop(c);
                    past_end(ended, true);
                }
            }
            Err(e) => {
                c.invalid(Direction::In, kind);
                tracing::warn!("from another host on {key}: {e}; skipped");
            }
        }
        Ok(())
    }
}
