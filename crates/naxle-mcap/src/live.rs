//! The live view: the recording's messages served on a Foxglove WebSocket while the run goes on
//! (Foxglove's SDK server, protocol `foxglove.sdk.v1`), paced at a real-time factor if asked.

/// Where and how fast to serve a live view ([`crate::RecordOptions::live`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LiveOptions {
    /// The address to listen on (`127.0.0.1`: this machine only; `0.0.0.0`: every interface).
    pub host: String,
    /// The port (`8765`, Foxglove's default; `0`: any free port, see
    /// [`crate::McapRecorder::live_port`]).
    pub port: u16,
}

impl Default for LiveOptions {
    fn default() -> Self {
        LiveOptions {
            host: "127.0.0.1".into(),
            port: 8765,
        }
    }
}

impl LiveOptions {
    /// Checks the host (not empty).
    pub fn check(&self) -> Result<(), crate::McapError> {
        if self.host.trim().is_empty() {
            return Err(crate::McapError::Invalid(
                "live host is empty: give an address such as 127.0.0.1".into(),
            ));
        }
        Ok(())
    }
}

#[cfg(feature = "live")]
pub(crate) use server::LiveServer;

#[cfg(feature = "live")]
mod server {
    use std::sync::Arc;

    use foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServerHandle};

    use super::LiveOptions;
    use crate::McapError;

    /// A running server with one raw channel per recording channel: the writer logs the bytes
    /// it writes to the file to the server too (one context per recorder: no global state).
    pub(crate) struct LiveServer {
        _context: Arc<Context>,
        server: Option<WebSocketServerHandle>,
        channels: Vec<Option<Arc<RawChannel>>>,
    }

    impl LiveServer {
        /// Binds the server and declares `channels` (topic, schema name, descriptor; `None`: a
        /// recording channel the view does not serve, logged to nowhere).
        pub fn start(
            options: &LiveOptions,
            channels: &[Option<(&str, String, Vec<u8>)>],
        ) -> Result<LiveServer, McapError> {
            options.check()?;
            let context = Context::new();
            let bind = |e: foxglove::FoxgloveError| {
                McapError::Invalid(format!(
                    "cannot serve the live view on {}:{}: {e}",
                    options.host, options.port
                ))
            };
            let builder = context
                .websocket_server()
                .name(format!("naxle {}", env!("CARGO_PKG_VERSION")))
                .bind(options.host.clone(), options.port);
            // The SDK starts its tokio runtime here; a failure to do so is an error, not a panic.
            let server =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| builder.start_blocking()))
                    .map_err(|_| {
                        McapError::Invalid("cannot start the live view's runtime (threads)".into())
                    })?
                    .map_err(bind)?;
            let channels = channels
                .iter()
                .map(|c| {
                    c.as_ref()
                        .map(|(topic, name, data)| {
                            context
                                .channel_builder(*topic)
                                .message_encoding("protobuf")
                                .schema(Schema::new(name.clone(), "protobuf", data.clone()))
                                .build_raw()
                                .map_err(bind)
                        })
                        .transpose()
                })
                .collect::<Result<Vec<_>, _>>()?;
            Ok(LiveServer {
                _context: context,
                server: Some(server),
                channels,
            })
        }

        /// The port the server listens on.
        pub fn port(&self) -> u16 {
            self.server.as_ref().map_or(0, WebSocketServerHandle::port)
        }

        /// Sends a message of channel `k` to every subscribed client.
        pub fn log(&self, k: usize, ns: u64, data: &[u8]) {
            if let Some(Some(c)) = self.channels.get(k) {
                c.log_with_meta(data, PartialMetadata { log_time: Some(ns) });
            }
        }
    }

    impl Drop for LiveServer {
        fn drop(&mut self) {
            if let Some(server) = self.server.take() {
                server.stop().wait_blocking();
            }
        }
    }
}

/// Without the `live` feature: no server can start.
#[cfg(not(feature = "live"))]
pub(crate) struct LiveServer;

#[cfg(not(feature = "live"))]
impl LiveServer {
    pub fn start(
        _options: &LiveOptions,
        _channels: &[Option<(&str, String, Vec<u8>)>],
    ) -> Result<LiveServer, crate::McapError> {
        Err(crate::McapError::Invalid(
            "this build of naxle-mcap has no live view (the `live` feature)".into(),
        ))
    }
    pub fn port(&self) -> u16 {
        0
    }
    pub fn log(&self, _k: usize, _ns: u64, _data: &[u8]) {}
}
