//! Opening, publishing and receiving on iceoryx2, the one way every fleet process does it.
//!
//! A [`Bus`] is a process's node, configured for one run ([`config_for_run`]). It opens typed
//! [`Outbox`]es (publisher + notifier) and [`Inbox`]es (subscriber + listener) with the limits of
//! [`Qos`], and [`Bus::wait`] sleeps until any of a set of inboxes was notified, a timeout passed,
//! or SIGINT/SIGTERM arrived.
//!
//! One file (about 650 lines before its tests) because [`Outbox`] and [`Inbox`] mirror each
//! other, port for port and limit for limit, and are read side by side.

use crate::gaps::SequenceGaps;
use crate::msg::{AgentTopic, Header, Message, MessageError};
use crate::names::RunId;
use crate::qos::Qos;
use core::time::Duration;
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{
    event as event_factory, publish_subscribe as pubsub_factory,
};

/// The iceoryx2 service variant fleet uses: shared memory between processes.
pub type Ipc = ipc::Service;

/// Why a bus operation failed; each variant names the service concerned.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// The node could not be created.
    #[error("cannot create the iceoryx2 node {name}: {detail}")]
    Node {
        /// Node name.
        name: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// A service could not be opened or created (often: another run id mixed in, or a process
    /// of an older build with a different message layout).
    #[error("cannot open service {service}: {detail}")]
    Service {
        /// Service name.
        service: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// A publisher, subscriber, notifier or listener could not be created.
    #[error("cannot create a port on {service}: {detail}")]
    Port {
        /// Service name.
        service: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// Sending failed.
    #[error("cannot send on {service}: {detail}")]
    Send {
        /// Service name.
        service: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// Receiving failed.
    #[error("cannot receive on {service}: {detail}")]
    Receive {
        /// Service name.
        service: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// A received message failed validation.
    #[error("invalid message on {service}: {error}")]
    Invalid {
        /// Service name.
        service: String,
        /// What was wrong.
        error: MessageError,
    },
    /// Waiting failed.
    #[error("cannot wait for events: {detail}")]
    Wait {
        /// iceoryx2's reason.
        detail: String,
    },
}

/// The iceoryx2 configuration of a run: the default one with the file prefix `fleet_<run-id>_`,
/// so every shared-memory file of the run is namespaced by its id. The root path stays iceoryx2's
/// default (`/tmp/iceoryx2/`).
pub fn config_for_run(run: &RunId) -> Config {
    let mut config = Config::default();
    // A RunId is 1..=32 characters of [A-Za-z0-9-], always a valid file name.
    if let Ok(prefix) = FileName::new(run.file_prefix().as_bytes()) {
        config.global.prefix = prefix;
    }
    config
}

/// Removes what iceoryx2 leaves of a finished run: the per-prefix global management segment in
/// `/dev/shm` (iceoryx2 keeps it after the last node is gone) and anything else carrying the run's
/// prefix there or under the root path: the event sockets in the root itself, the node and
/// service records, and the tags in each node's own folder (`nodes/<node id>/`, removed once
/// empty). A run whose processes were killed (`kill -9`) leaves all of these. Call it only when
/// every process of the run has ended. Returns how many files were removed.
pub fn remove_run_files(run: &RunId) -> usize {
    remove_run_files_in(run, crate::names::domain().as_deref())
}

/// [`remove_run_files`] for run `run` of fleet domain `domain` (`None`: no domain), whatever
/// this process's domain is: for a process that started others in another domain.
pub fn remove_run_files_in(run: &RunId, domain: Option<&str>) -> usize {
    let prefix = run.file_prefix_in(domain);
    let config = Config::default();
    let root = String::from_utf8_lossy(config.global.root_path().as_bytes()).into_owned();
    let root = std::path::Path::new(&root);
    // Removes the entries of `dir` with the run's prefix; how many.
    let remove_prefixed = |dir: &std::path::Path| {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return 0;
        };
        entries
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
            .filter(|e| std::fs::remove_file(e.path()).is_ok())
            .count()
    };
    let mut removed = 0;
    for dir in [
        std::path::Path::new("/dev/shm"),
        root,
        &root.join("nodes"),
        &root.join("services"),
    ] {
        removed += remove_prefixed(dir);
    }
    if let Ok(entries) = std::fs::read_dir(root.join("nodes")) {
        for node in entries.flatten().filter(|e| e.path().is_dir()) {
            let ours = remove_prefixed(&node.path());
            removed += ours;
            // A node's folder holds one node's tags: one that held this run's is this run's,
            // and goes once empty. Any other is left alone (a live run's may be empty for a
            // moment while its node starts).
            if ours > 0 {
                let _ = std::fs::remove_dir(node.path());
            }
        }
    }
    removed
}

/// The names of run `run`'s nodes whose processes are alive, `own`'s node left out: the
/// processes that still hold ports of the run (a node of a killed process is dead and does not
/// count; one whose details cannot be read is listed as `?`). Removing the run's files under a
/// live node makes its iceoryx2 warn "The static storage was already removed" for every port it
/// closes afterwards.
pub fn live_nodes(run: &RunId, own: Option<&Bus>) -> Vec<String> {
    let own_id = own.map(|bus| *bus.node.id());
    let mut names = Vec::new();
    let listed = Node::<Ipc>::list(&config_for_run(run), |state| {
        if let NodeState::Alive(view) = state {
            if Some(*view.id()) != own_id {
                names.push(
                    view.details()
                        .as_ref()
                        .map(|d| d.name().to_string())
                        .unwrap_or_else(|| "?".to_string()),
                );
            }
        }
        CallbackProgression::Continue
    });
    if let Err(e) = listed {
        tracing::warn!(run = %run, "cannot list the run's nodes: {e:?}");
    }
    names
}

/// Bytes of shared memory the run's files hold in `/dev/shm` right now (allocated blocks), and
/// how many files.
pub fn run_shared_memory(run: &RunId) -> (u64, usize) {
    use std::os::unix::fs::MetadataExt;
    let prefix = run.file_prefix();
    let mut total = (0, 0);
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for entry in entries.flatten() {
            if entry.file_name().to_string_lossy().starts_with(&prefix) {
                if let Ok(meta) = entry.metadata() {
                    total.0 += meta.blocks() * 512;
                    total.1 += 1;
                }
            }
        }
    }
    total
}

/// How a wait ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitOutcome {
    /// At least one inbox was notified.
    Notified,
    /// The timeout passed with no notification.
    Timeout,
    /// SIGINT or SIGTERM was received: shut down cleanly.
    Terminate,
}

/// A publish-subscribe service with its paired event service.
pub(crate) type ServicePair<T> = (
    pubsub_factory::PortFactory<Ipc, T, ()>,
    event_factory::PortFactory<Ipc>,
);

/// A publisher and its notifier, and the services they belong to.
pub(crate) type SendingPorts<T> = (Publisher<Ipc, T, ()>, Notifier<Ipc>, ServicePair<T>);

/// A subscriber and its listener, and the services they belong to.
pub(crate) type ReceivingPorts<T> = (Subscriber<Ipc, T, ()>, Listener<Ipc>, ServicePair<T>);

/// A process's connection to one run's bus.
pub struct Bus {
    node: Node<Ipc>,
    waitset: WaitSet<Ipc>,
    run: RunId,
    qos: Qos,
}

impl Bus {
    /// Creates the node `name` of run `run`, with limits for `agents` robots.
    pub fn open(run: &RunId, agents: usize, name: &str) -> Result<Self, BusError> {
        let node_err = |detail: String| BusError::Node {
            name: name.to_string(),
            detail,
        };
        let node_name = NodeName::new(name).map_err(|e| node_err(format!("{e:?}")))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&config_for_run(run))
            .create::<Ipc>()
            .map_err(|e| node_err(format!("{e:?}")))?;
        let waitset = WaitSetBuilder::new()
            .create::<Ipc>()
            .map_err(|e| node_err(format!("{e:?}")))?;
        Ok(Self {
            node,
            waitset,
            run: run.clone(),
            qos: Qos::for_agents(agents),
        })
    }

    /// The run this bus belongs to.
    pub fn run(&self) -> &RunId {
        &self.run
    }

    /// The limits in use.
    pub fn qos(&self) -> Qos {
        self.qos
    }

    pub(crate) fn services<T: Message>(&self, service: &str) -> Result<ServicePair<T>, BusError> {
        let err = |detail: String| BusError::Service {
            service: service.to_string(),
            detail,
        };
        let name = ServiceName::new(service).map_err(|e| err(format!("{e:?}")))?;
        let q = self.qos;
        let data = self
            .node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .max_publishers(q.max_publishers)
            .max_subscribers(q.max_subscribers)
            .max_nodes(q.max_nodes)
            .history_size(q.history)
            .subscriber_max_buffer_size(q.max_buffer)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| err(format!("{e:?}")))?;
        let event = self
            .node
            .service_builder(&name)
            .event()
            .max_notifiers(q.max_notifiers)
            .max_listeners(q.max_listeners)
            .max_nodes(q.max_nodes)
            .open_or_create()
            .map_err(|e| err(format!("{e:?}")))?;
        Ok((data, event))
    }

    /// A publisher and its notifier on `service`, with the services they keep open.
    pub(crate) fn sending_ports<T: Message>(
        &self,
        service: &str,
    ) -> Result<SendingPorts<T>, BusError> {
        let (data, event) = self.services::<T>(service)?;
        let err = |detail: String| BusError::Port {
            service: service.to_string(),
            detail,
        };
        let publisher = data
            .publisher_builder()
            .create()
            .map_err(|e| err(format!("{e:?}")))?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|e| err(format!("{e:?}")))?;
        Ok((publisher, notifier, (data, event)))
    }

    /// A subscriber keeping up to `buffer` samples and its listener on `service`, with the
    /// services they keep open.
    pub(crate) fn receiving_ports<T: Message>(
        &self,
        service: &str,
        buffer: usize,
    ) -> Result<ReceivingPorts<T>, BusError> {
        let (data, event) = self.services::<T>(service)?;
        let err = |detail: String| BusError::Port {
            service: service.to_string(),
            detail,
        };
        let subscriber = data
            .subscriber_builder()
            .buffer_size(buffer.min(self.qos.max_buffer))
            .create()
            .map_err(|e| err(format!("{e:?}")))?;
        let listener = event
            .listener_builder()
            .create()
            .map_err(|e| err(format!("{e:?}")))?;
        Ok((subscriber, listener, (data, event)))
    }

    /// Opens (or creates) `service` for sending `T`; `sender` goes into every header.
    pub fn outbox<T: Message>(&self, service: &str, sender: u32) -> Result<Outbox<T>, BusError> {
        let (publisher, notifier, (data, event)) = self.sending_ports::<T>(service)?;
        Ok(Outbox {
            publisher,
            notifier,
            _data: data,
            _event: event,
            service: service.to_string(),
            sender,
            seq: 0,
        })
    }

    /// Opens (or creates) `service` for receiving `T`, keeping up to `buffer` samples.
    pub fn inbox<T: Message>(&self, service: &str, buffer: usize) -> Result<Inbox<T>, BusError> {
        let (subscriber, listener, (data, event)) = self.receiving_ports::<T>(service, buffer)?;
        Ok(Inbox {
            subscriber,
            listener,
            _data: data,
            _event: event,
            service: service.to_string(),
            gaps: SequenceGaps::new(),
        })
    }

    /// A [`Waiter`] on `inboxes`: they stay attached to this bus's wait set for the waiter's
    /// life, so each wait costs one `epoll` call, not an attach and detach per inbox.
    pub fn waiter<'a>(&'a self, inboxes: &[&'a dyn Wakeable]) -> Result<Waiter<'a>, BusError> {
        let mut guards = Vec::with_capacity(inboxes.len());
        for inbox in inboxes {
            guards.push(
                self.waitset
                    .attach_notification(inbox.listener())
                    .map_err(|e| BusError::Wait {
                        detail: format!("{e:?}"),
                    })?,
            );
        }
        Ok(Waiter {
            waitset: &self.waitset,
            guards,
            inboxes: inboxes.to_vec(),
        })
    }

    /// Sleeps until one of `inboxes` is notified, `timeout` passes, or a termination signal
    /// arrives (a one-off [`Bus::waiter`]).
    pub fn wait(
        &self,
        inboxes: &[&dyn Wakeable],
        timeout: Duration,
    ) -> Result<WaitOutcome, BusError> {
        self.waiter(inboxes)?.wait(timeout)
    }

    /// Sleeps `duration` (real-time pacing), returning `Terminate` if a signal arrived.
    pub fn sleep(&self, duration: Duration) -> WaitOutcome {
        match self.node.wait(duration) {
            Ok(()) => WaitOutcome::Timeout,
            Err(_) => WaitOutcome::Terminate,
        }
    }

    /// True once SIGINT or SIGTERM was received.
    pub fn termination_requested(&self) -> bool {
        self.node.wait(Duration::ZERO).is_err()
    }
}

use iceoryx2::waitset::WaitSetRunResult;

/// Inboxes attached to a bus's wait set, to sleep on again and again.
///
/// [`Waiter::wait`] consumes the pending notifications of all its inboxes before returning, so
/// the caller must drain every inbox it cares about after each wait, and should drain before it
/// waits: a message whose notification an earlier wait consumed is found only by draining.
pub struct Waiter<'a> {
    waitset: &'a WaitSet<Ipc>,
    guards: Vec<iceoryx2::waitset::WaitSetGuard<'a, 'a, Ipc>>,
    inboxes: Vec<&'a dyn Wakeable>,
}

impl Waiter<'_> {
    /// Sleeps until an inbox is notified, `timeout` passes, or SIGINT/SIGTERM arrives. Only the
    /// notifications of the inboxes that woke it are consumed (one receive each): the others
    /// wake the next wait.
    pub fn wait(&self, timeout: Duration) -> Result<WaitOutcome, BusError> {
        // Nothing collected: a control loop's wait allocates nothing.
        self.wait_then(timeout, |_| {})
    }

    /// [`Waiter::wait`], and the indices (in the order the inboxes were given) of the inboxes
    /// that woke it, in `woken` (cleared first), so that a caller with many inboxes drains
    /// only those: a wake-up per message times every inbox adds up.
    pub fn wait_noting(
        &self,
        timeout: Duration,
        woken: &mut Vec<usize>,
    ) -> Result<WaitOutcome, BusError> {
        woken.clear();
        let outcome = self.wait_then(timeout, |i| woken.push(i))?;
        woken.sort_unstable();
        woken.dedup();
        Ok(outcome)
    }

    /// The wait itself: each inbox that woke it has its notifications consumed and its index
    /// handed to `woke`.
    fn wait_then(
        &self,
        timeout: Duration,
        mut woke: impl FnMut(usize),
    ) -> Result<WaitOutcome, BusError> {
        let mut notified = false;
        let result = self
            .waitset
            .wait_and_process_once_with_timeout(
                |id| {
                    for (i, guard) in self.guards.iter().enumerate() {
                        if id.has_event_from(guard) {
                            self.inboxes[i].consume_notifications();
                            notified = true;
                            woke(i);
                        }
                    }
                    CallbackProgression::Continue
                },
                timeout,
            )
            .map_err(|e| BusError::Wait {
                detail: format!("{e:?}"),
            })?;
        Ok(match result {
            WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt => {
                WaitOutcome::Terminate
            }
            _ if notified => WaitOutcome::Notified,
            _ => WaitOutcome::Timeout,
        })
    }
}

/// Something [`Bus::wait`] can sleep on.
pub trait Wakeable {
    /// The listener whose notifications wake the waiter.
    fn listener(&self) -> &Listener<Ipc>;
    /// Consumes pending notifications.
    fn consume_notifications(&self) {
        let _ = self.listener().try_wait(|_| {});
    }
}

/// A typed publisher with its notifier: `send` writes the sample in place and wakes subscribers.
pub struct Outbox<T: Message> {
    publisher: Publisher<Ipc, T, ()>,
    notifier: Notifier<Ipc>,
    _data: pubsub_factory::PortFactory<Ipc, T, ()>,
    _event: event_factory::PortFactory<Ipc>,
    service: String,
    sender: u32,
    seq: u64,
}

impl<T: Message> Outbox<T> {
    /// Sends `msg` after stamping its header's `sender` and `seq`, then notifies.
    pub fn send(&mut self, msg: &T) -> Result<(), BusError> {
        let mut stamped = *msg;
        let header = stamped.header_mut();
        header.sender = self.sender;
        header.seq = self.seq;
        publish(&self.publisher, &self.notifier, &self.service, &stamped)?;
        self.seq += 1;
        Ok(())
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// Sends `msg` as it is on `publisher`, then notifies: the sample is there before anyone is
/// woken for it. What every fleet publisher does ([`Outbox`], and a bridge's feeds).
pub(crate) fn publish<T: Message>(
    publisher: &Publisher<Ipc, T, ()>,
    notifier: &Notifier<Ipc>,
    service: &str,
    msg: &T,
) -> Result<(), BusError> {
    let err = |detail: String| BusError::Send {
        service: service.to_string(),
        detail,
    };
    let sample = publisher.loan_uninit().map_err(|e| err(format!("{e:?}")))?;
    sample
        .write_payload(*msg)
        .send()
        .map_err(|e| err(format!("{e:?}")))?;
    notifier.notify().map_err(|e| err(format!("{e:?}")))?;
    Ok(())
}

/// A typed subscriber with its listener.
pub struct Inbox<T: Message> {
    subscriber: Subscriber<Ipc, T, ()>,
    listener: Listener<Ipc>,
    _data: pubsub_factory::PortFactory<Ipc, T, ()>,
    _event: event_factory::PortFactory<Ipc>,
    service: String,
    gaps: SequenceGaps,
}

impl<T: Message> Inbox<T> {
    /// This inbox was opened before anyone published on it (a run's own monitor, subscribed
    /// before the run starts): a sender's first message must be number 0, and one that is not
    /// counts what came before it as lost ([`Inbox::lost`]).
    pub fn counting_from_start(mut self) -> Self {
        self.gaps = SequenceGaps::from_start();
        self
    }

    /// Messages that never reached this inbox so far: gaps in the senders' sequence numbers
    /// (a buffer that overflowed, a link that dropped them). The first gap is logged as a
    /// warning naming the service, later ones at debug level.
    pub fn lost(&self) -> u64 {
        self.gaps.lost()
    }

    /// Notes a received message's sequence number, and says so once numbers go missing.
    fn note_sequence(&self, header: &Header) {
        let earlier = self.gaps.lost();
        if let Some(gap) = self.gaps.observe(header.sender, header.seq) {
            let (missing, sender, next) = (gap.missing(), gap.sender, gap.next);
            if earlier == 0 {
                tracing::warn!(
                    service = %self.service,
                    sender,
                    missing,
                    next,
                    "messages lost on the way: sequence numbers skipped (later gaps on this service are logged at debug level)"
                );
            } else {
                tracing::debug!(service = %self.service, sender, missing, next, "messages lost on the way");
            }
        }
    }

    /// The next queued message, unvalidated.
    pub fn receive_raw(&self) -> Result<Option<T>, BusError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => {
                self.note_sequence(sample.payload().header());
                Ok(Some(*sample.payload()))
            }
            Ok(None) => Ok(None),
            Err(e) => Err(BusError::Receive {
                service: self.service.clone(),
                detail: format!("{e:?}"),
            }),
        }
    }

    /// The next queued message, validated against `known_ids`. An invalid one is an error the
    /// caller logs and skips; the queue moves on.
    pub fn receive(&self, known_ids: &[u32]) -> Result<Option<T>, BusError> {
        match self.receive_raw()? {
            Some(msg) => match msg.validate(known_ids) {
                Ok(()) => Ok(Some(msg)),
                Err(error) => Err(BusError::Invalid {
                    service: self.service.clone(),
                    error,
                }),
            },
            None => Ok(None),
        }
    }

    /// The next valid message, if any: an invalid one is logged (with its service and field)
    /// and skipped, a receive failure is logged and ends the drain. The way every fleet process
    /// drains its inboxes.
    pub fn next_valid(&self, known_ids: &[u32]) -> Option<T> {
        self.next_valid_with(known_ids, |msg| *msg)
    }

    /// [`Inbox::next_valid`] handing `read` the message where it lies in shared memory, not a
    /// copy: a perception is tens of kilobytes, and a controller that copies one before it
    /// answers its state answers later.
    pub fn next_valid_with<R>(&self, known_ids: &[u32], read: impl FnOnce(&T) -> R) -> Option<R> {
        loop {
            let sample = match self.subscriber.receive() {
                Ok(Some(sample)) => sample,
                Ok(None) => return None,
                Err(e) => {
                    let e = BusError::Receive {
                        service: self.service.clone(),
                        detail: format!("{e:?}"),
                    };
                    tracing::warn!("{e}");
                    return None;
                }
            };
            self.note_sequence(sample.payload().header());
            match sample.payload().validate(known_ids) {
                Ok(()) => return Some(read(sample.payload())),
                Err(error) => {
                    let e = BusError::Invalid {
                        service: self.service.clone(),
                        error,
                    };
                    tracing::warn!("{e}");
                }
            }
        }
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

impl<T: AgentTopic> Inbox<T> {
    /// [`Inbox::next_valid`] on agent `owner`'s topic: a message in another agent's name is
    /// logged and skipped as well (taken, one agent's topic could speak for another: its goal
    /// reached, its trajectory, its statistics).
    pub fn next_valid_of(&self, known_ids: &[u32], owner: u32) -> Option<T> {
        loop {
            let msg = self.next_valid(known_ids)?;
            if msg.agent() == owner {
                return Some(msg);
            }
            let e = BusError::Invalid {
                service: self.service.clone(),
                error: MessageError::ForeignAgent {
                    message: T::NAME,
                    value: msg.agent(),
                    topic: owner,
                },
            };
            tracing::warn!("{e}");
        }
    }
}

impl<T: Message> Wakeable for Inbox<T> {
    fn listener(&self) -> &Listener<Ipc> {
        &self.listener
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{RobotState, Trajectory, TrajectoryPoint};

    /// A unique run id whose files are removed when it goes out of scope (declare it first, so
    /// it is dropped after the bus).
    struct TestRun(RunId);
    impl Drop for TestRun {
        fn drop(&mut self) {
            remove_run_files(&self.0);
        }
    }
    impl std::ops::Deref for TestRun {
        type Target = RunId;
        fn deref(&self) -> &RunId {
            &self.0
        }
    }
    fn run(name: &str) -> TestRun {
        TestRun(RunId::new(&format!("ut-{name}-{}", std::process::id())).unwrap())
    }

    #[test]
    fn a_sent_state_arrives_validated_and_stamped() {
        let run = run("state");
        let bus = Bus::open(&run, 2, "test").unwrap();
        let inbox: Inbox<RobotState> = bus.inbox(&run.robot_state(1), 4).unwrap();
        let mut outbox: Outbox<RobotState> = bus.outbox(&run.robot_state(1), 0).unwrap();
        let msg = RobotState {
            id: 1,
            x: 2.0,
            v: 1.5,
            ..Default::default()
        };
        outbox.send(&msg).unwrap();
        outbox.send(&msg).unwrap();
        assert_eq!(
            bus.wait(&[&inbox], Duration::from_secs(5)).unwrap(),
            WaitOutcome::Notified
        );
        let first = inbox.receive(&[1, 2]).unwrap().unwrap();
        let second = inbox.receive(&[1, 2]).unwrap().unwrap();
        assert_eq!((first.x, first.header.seq, second.header.seq), (2.0, 0, 1));
        assert!(inbox.receive(&[1, 2]).unwrap().is_none());
        assert_eq!(
            bus.wait(&[&inbox], Duration::from_millis(1)).unwrap(),
            WaitOutcome::Timeout
        );
    }

    #[test]
    fn an_inbox_drained_too_late_counts_what_its_buffer_dropped() {
        let run = run("overflow");
        let bus = Bus::open(&run, 1, "test").unwrap();
        let inbox: Inbox<RobotState> = bus.inbox(&run.robot_state(1), 2).unwrap();
        let mut outbox: Outbox<RobotState> = bus.outbox(&run.robot_state(1), 1).unwrap();
        let state = |x| RobotState {
            id: 1,
            x,
            ..Default::default()
        };
        outbox.send(&state(0.0)).unwrap();
        assert_eq!(inbox.next_valid(&[1]).map(|s| s.x), Some(0.0));
        // Five more before the next drain: a buffer of two keeps the newest two.
        for x in 1..=5 {
            outbox.send(&state(x as f64)).unwrap();
        }
        let kept: Vec<f64> = std::iter::from_fn(|| inbox.next_valid(&[1]))
            .map(|s| s.x)
            .collect();
        assert_eq!(kept, [4.0, 5.0]);
        assert_eq!(inbox.lost(), 3);
    }

    #[test]
    fn a_waiter_names_the_inboxes_that_woke_it() {
        let run = run("noting");
        let bus = Bus::open(&run, 3, "test").unwrap();
        let inboxes: Vec<Inbox<RobotState>> = (1..=3)
            .map(|id| bus.inbox(&run.robot_state(id), 4).unwrap())
            .collect();
        let mut outboxes: Vec<Outbox<RobotState>> = (1..=3)
            .map(|id| bus.outbox(&run.robot_state(id), 0).unwrap())
            .collect();
        let wakeables: Vec<&dyn Wakeable> = inboxes.iter().map(|i| i as &dyn Wakeable).collect();
        let waiter = bus.waiter(&wakeables).unwrap();
        for i in [2, 0, 2] {
            let id = i as u32 + 1;
            outboxes[i]
                .send(&RobotState {
                    id,
                    ..Default::default()
                })
                .unwrap();
        }
        let mut woken = vec![7];
        let outcome = waiter
            .wait_noting(Duration::from_secs(5), &mut woken)
            .unwrap();
        assert_eq!(
            (outcome, woken.as_slice()),
            (WaitOutcome::Notified, &[0, 2][..])
        );
        // Their notifications are consumed: the next wait times out with none.
        let outcome = waiter
            .wait_noting(Duration::from_millis(1), &mut woken)
            .unwrap();
        assert_eq!((outcome, woken.len()), (WaitOutcome::Timeout, 0));
    }

    #[test]
    fn an_invalid_message_is_rejected_with_its_field() {
        let run = run("invalid");
        let bus = Bus::open(&run, 2, "test").unwrap();
        let inbox: Inbox<Trajectory> = bus.inbox(&run.agent_trajectory(1), 4).unwrap();
        let mut outbox: Outbox<Trajectory> = bus.outbox(&run.agent_trajectory(1), 1).unwrap();
        let mut traj = Trajectory {
            agent: 1,
            length: 3.0,
            width: 1.6,
            ..Default::default()
        };
        traj.set_points(&[TrajectoryPoint {
            t: 0.0,
            x: f64::NAN,
            ..Default::default()
        }]);
        outbox.send(&traj).unwrap();
        let err = inbox.receive(&[1]).unwrap_err().to_string();
        assert!(err.contains("points.x"), "{err}");
        // An unknown sender id is rejected too.
        let traj = Trajectory {
            agent: 1,
            ..Default::default()
        };
        outbox.send(&traj).unwrap();
        assert!(inbox.receive(&[2]).is_err());
    }

    #[test]
    fn on_an_agents_topic_a_message_in_another_agents_name_is_skipped() {
        let run = run("foreign");
        let bus = Bus::open(&run, 1, "test").unwrap();
        let inbox: Inbox<Trajectory> = bus.inbox(&run.agent_trajectory(1), 4).unwrap();
        let mut outbox: Outbox<Trajectory> = bus.outbox(&run.agent_trajectory(1), 1).unwrap();
        for agent in [2, 1] {
            outbox
                .send(&Trajectory {
                    agent,
                    ..Default::default()
                })
                .unwrap();
        }
        // Agent 2's is skipped; agent 1's, sent after it, is the one taken.
        let taken = inbox
            .next_valid_of(&[1, 2], 1)
            .expect("agent 1's trajectory");
        assert_eq!(taken.agent, 1);
        assert!(inbox.next_valid_of(&[1, 2], 1).is_none());
    }

    #[test]
    fn runs_with_different_ids_do_not_see_each_other() {
        let (a, b) = (run("iso-a"), run("iso-b"));
        let bus_a = Bus::open(&a, 1, "a").unwrap();
        let bus_b = Bus::open(&b, 1, "b").unwrap();
        // The same service name in both runs: only the run id differs.
        let name = "fleet/shared/robot/1/state";
        let inbox_b: Inbox<RobotState> = bus_b.inbox(name, 4).unwrap();
        let mut out_a: Outbox<RobotState> = bus_a.outbox(name, 0).unwrap();
        out_a
            .send(&RobotState {
                id: 1,
                ..Default::default()
            })
            .unwrap();
        assert!(inbox_b.receive(&[1]).unwrap().is_none());
    }

    #[test]
    fn a_killed_runs_files_are_all_removed() {
        let run = run("killed");
        let bus = Bus::open(&run, 1, "k").unwrap();
        let inbox: Inbox<RobotState> = bus.inbox(&run.robot_state(1), 4).unwrap();
        // What `kill -9` leaves: nothing is dropped, so nothing is cleaned up.
        std::mem::forget(inbox);
        std::mem::forget(bus);
        let config = Config::default();
        let root = String::from_utf8_lossy(config.global.root_path().as_bytes()).into_owned();
        let root = std::path::Path::new(&root);
        let prefixed = |dir: &std::path::Path| -> Vec<String> {
            std::fs::read_dir(dir)
                .map(|d| {
                    d.flatten()
                        .map(|e| e.file_name().to_string_lossy().into_owned())
                        .filter(|n| n.starts_with(&run.file_prefix()))
                        .collect()
                })
                .unwrap_or_default()
        };
        let everywhere = || {
            let mut dirs = vec![
                std::path::PathBuf::from("/dev/shm"),
                root.to_path_buf(),
                root.join("nodes"),
                root.join("services"),
            ];
            if let Ok(d) = std::fs::read_dir(root.join("nodes")) {
                dirs.extend(d.flatten().map(|e| e.path()).filter(|p| p.is_dir()));
            }
            dirs.iter().flat_map(|d| prefixed(d)).collect::<Vec<_>>()
        };
        assert!(!everywhere().is_empty(), "the run left nothing to clean");
        assert!(remove_run_files(&run) > 0);
        assert_eq!(everywhere(), Vec::<String>::new());
    }

    #[test]
    fn live_nodes_lists_the_runs_other_live_nodes_only() {
        let other = run("live-nodes-other");
        let run = run("live-nodes");
        let own = Bus::open(&run, 1, "own").unwrap();
        assert_eq!(live_nodes(&run, Some(&own)), Vec::<String>::new());
        let driver = Bus::open(&run, 1, "robot-driver").unwrap();
        assert_eq!(
            live_nodes(&run, Some(&own)),
            vec!["robot-driver".to_string()]
        );
        let mut both = live_nodes(&run, None);
        both.sort();
        assert_eq!(both, vec!["own".to_string(), "robot-driver".to_string()]);
        drop(driver);
        assert_eq!(live_nodes(&run, Some(&own)), Vec::<String>::new());
        // Another run's nodes are not this run's.
        let _theirs = Bus::open(&other, 1, "theirs").unwrap();
        assert_eq!(live_nodes(&run, Some(&own)), Vec::<String>::new());
    }

    #[test]
    fn a_finished_run_leaves_no_files_behind() {
        let run = run("cleanup");
        {
            let bus = Bus::open(&run, 1, "c").unwrap();
            let _inbox: Inbox<RobotState> = bus.inbox(&run.robot_state(1), 4).unwrap();
        }
        remove_run_files(&run);
        let left = std::fs::read_dir("/dev/shm")
            .unwrap()
            .flatten()
            .filter(|e| {
                e.file_name()
                    .to_string_lossy()
                    .starts_with(&run.file_prefix())
            })
            .count();
        assert_eq!(left, 0);
    }
}
