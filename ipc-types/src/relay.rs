//! The ports of a bridge between this host's bus and another transport: a [`Tap`] reads what
//! this host's processes publish on a service, a [`Feed`] publishes there what came from
//! elsewhere, header and all, exactly as it was sent.
//!
//! A bridge must not send back what it brought in: a [`Tap`] skips every sample published by
//! the bridge's own feeds, told apart by iceoryx2's publisher id.

use crate::bus::{Bus, BusError, Ipc, ServicePair, Wakeable};
use crate::msg::Message;
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;

/// The id of a [`Feed`]'s publisher, which every [`Tap`] of the same bridge skips.
pub type FeedId = UniquePublisherId;

/// Reads a service as this host's processes publish it.
pub struct Tap<T: Message> {
    subscriber: Subscriber<Ipc, T, ()>,
    listener: Listener<Ipc>,
    _services: ServicePair<T>,
    service: String,
}

/// Publishes on a service what another host published there.
pub struct Feed<T: Message> {
    publisher: Publisher<Ipc, T, ()>,
    notifier: Notifier<Ipc>,
    _services: ServicePair<T>,
    service: String,
}

impl Bus {
    /// A [`Tap`] on `service`, keeping up to `buffer` samples.
    pub fn tap<T: Message>(&self, service: &str, buffer: usize) -> Result<Tap<T>, BusError> {
        let (subscriber, listener, services) = self.receiving_ports::<T>(service, buffer)?;
        Ok(Tap {
            subscriber,
            listener,
            _services: services,
            service: service.to_string(),
        })
    }

    /// A [`Feed`] on `service`.
    pub fn feed<T: Message>(&self, service: &str) -> Result<Feed<T>, BusError> {
        let (publisher, notifier, services) = self.sending_ports::<T>(service)?;
        Ok(Feed {
            publisher,
            notifier,
            _services: services,
            service: service.to_string(),
        })
    }
}

/// What a [`Tap`] took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tapped<T> {
    /// A valid message published on this host.
    Local(T),
    /// An invalid one (logged), skipped.
    Invalid,
    /// One of the bridge's own, brought in from elsewhere, skipped.
    Echo,
}

impl<T: Message> Tap<T> {
    /// The next queued sample, or `None` when none is queued (a receive failure is logged and
    /// counts as none).
    pub fn next(&self, known_ids: &[u32], feeds: &[FeedId]) -> Option<Tapped<T>> {
        let sample = match self.subscriber.receive() {
            Ok(Some(sample)) => sample,
            Ok(None) => return None,
            Err(e) => {
                tracing::warn!("cannot receive on {}: {e:?}", self.service);
                return None;
            }
        };
        if feeds.contains(&sample.header().publisher_id()) {
            return Some(Tapped::Echo);
        }
        match sample.payload().validate(known_ids) {
            Ok(()) => Some(Tapped::Local(*sample.payload())),
            Err(error) => {
                let e = BusError::Invalid {
                    service: self.service.clone(),
                    error,
                };
                tracing::warn!("{e}");
                Some(Tapped::Invalid)
            }
        }
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

impl<T: Message> Wakeable for Tap<T> {
    fn listener(&self) -> &Listener<Ipc> {
        &self.listener
    }
}

impl<T: Message> Feed<T> {
    /// Its publisher's id, for the taps to skip.
    pub fn id(&self) -> FeedId {
        self.publisher.id()
    }

    /// Publishes `msg` as it is (its header's sender and sequence number stay the original
    /// publisher's), then notifies: the sample is there before anyone is woken for it.
    pub fn forward(&mut self, msg: &T) -> Result<(), BusError> {
        crate::bus::publish(&self.publisher, &self.notifier, &self.service, msg)
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}
