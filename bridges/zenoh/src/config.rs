//! Transport configuration and session opening.

use serde::Serialize;
pub use stride_core::config::run::{SessionMode, TransportConfig};
use zenoh::Wait;

use super::TransportError;

/// The zenoh configuration a [`TransportConfig`] stands for. Everything that
/// could open a socket is set explicitly, so nothing listens beyond what is listed.
pub fn zenoh_config(cfg: &TransportConfig) -> Result<zenoh::Config, TransportError> {
    {
        let this = cfg;
        if this.key_prefix.is_empty() || this.key_prefix.contains(['*', '$', '?', '#']) {
            return Err(TransportError::Config(format!("key_prefix {:?} is not a plain key", this.key_prefix)));
        }
        let mode = match this.mode {
            SessionMode::Peer => "peer",
            SessionMode::Client => "client",
        };
        if this.mode == SessionMode::Client && this.connect.is_empty() {
            return Err(TransportError::Config("client mode needs at least one `connect` endpoint".into()));
        }
        let listen: &[String] = match this.mode {
            SessionMode::Peer => &this.listen,
            SessionMode::Client => &[],
        };
        let mut c = zenoh::Config::default();
        let set = |c: &mut zenoh::Config, k: &str, v: String| {
            c.insert_json5(k, &v).map_err(|e| TransportError::Config(format!("{k} = {v}: {e}")))
        };
        set(&mut c, "mode", js(mode))?;
        set(&mut c, "listen/endpoints", js(listen))?;
        set(&mut c, "connect/endpoints", js(&this.connect))?;
        set(&mut c, "scouting/multicast/enabled", js(&this.multicast_scouting))?;
        // No admin space: a control link, not a database.
        set(&mut c, "adminspace/enabled", "false".into())?;
        // Retry connecting quickly (default starts at 1 s), so whichever side starts first is fine.
        set(
            &mut c,
            "connect/retry",
            r#"{"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}"#.into(),
        )?;
        Ok(c)
    }
}

fn js<T: Serialize + ?Sized>(v: &T) -> String {
    serde_json::to_string(v).expect("plain values serialise")
}

/// Open a zenoh session from a [`TransportConfig`].
pub fn open_session(cfg: &TransportConfig) -> Result<zenoh::Session, TransportError> {
    zenoh::open(zenoh_config(cfg)?).wait().map_err(TransportError::zenoh)
}

/// The key expressions of one robot instance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    /// `<prefix>/<id>`
    pub root: String,
    /// Robot instance id.
    pub id: String,
}

impl Keys {
    /// Keys for `<prefix>/<id>/...`.
    pub fn new(prefix: &str, id: &str) -> Self {
        Self { root: format!("{prefix}/{id}"), id: id.to_owned() }
    }
    /// Keys of robot instance `id` under a config's prefix.
    pub fn of(cfg: &TransportConfig, id: &str) -> Self {
        Self::new(&cfg.key_prefix, id)
    }
    fn k(&self, s: &str) -> String {
        format!("{}/{s}", self.root)
    }
    /// State, bridge → controller.
    pub fn state(&self) -> String {
        self.k("state")
    }
    /// Command, controller → bridge.
    pub fn command(&self) -> String {
        self.k("command")
    }
    /// Telemetry, controller → monitors.
    pub fn telemetry(&self) -> String {
        self.k("telemetry")
    }
    /// Velocity command, anyone → controller.
    pub fn cmd_vel(&self) -> String {
        self.k("cmd_vel")
    }
    /// Queryable on the controller: effective config (TOML).
    pub fn config(&self) -> String {
        self.k("config")
    }
    /// Queryable on the bridge: JSON [`super::BridgeInfo`].
    pub fn bridge_info(&self) -> String {
        self.k("bridge/info")
    }
    /// Bridge events (JSON).
    pub fn bridge_event(&self) -> String {
        self.k("bridge/event")
    }
    /// Liveliness token of the bridge.
    pub fn alive_bridge(&self) -> String {
        self.k("alive/bridge")
    }
    /// Liveliness token of the controller.
    pub fn alive_controller(&self) -> String {
        self.k("alive/controller")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_unknown_fields() {
        let c: TransportConfig = toml::from_str("").unwrap();
        assert_eq!(c, TransportConfig::default());
        assert_eq!(c.listen, ["tcp/127.0.0.1:7447"]);
        assert!(!c.multicast_scouting);
        assert!(toml::from_str::<TransportConfig>("listn = []").is_err());
        let c: TransportConfig = toml::from_str("mode = \"client\"\nconnect = [\"tcp/10.0.0.2:7447\"]").unwrap();
        assert_eq!(c.mode, SessionMode::Client);
        zenoh_config(&c).unwrap();
        assert!(toml::from_str::<TransportConfig>("mode = \"router\"").is_err());
    }

    #[test]
    fn keys() {
        let k = Keys::of(&TransportConfig::default(), "point_foot");
        assert_eq!(k.state(), "stride/point_foot/state");
        assert_eq!(k.alive_bridge(), "stride/point_foot/alive/bridge");
    }
}
