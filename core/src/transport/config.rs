//! Transport configuration and session opening.

use serde::{Deserialize, Serialize};
use zenoh::Wait;

use super::TransportError;

/// zenoh session mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SessionMode {
    /// Peer-to-peer (default): listens on `listen`, connects to `connect`.
    #[default]
    Peer,
    /// Client of a zenoh router given in `connect`; listens nowhere.
    Client,
}

fn default_listen() -> Vec<String> {
    vec!["tcp/127.0.0.1:7447".to_owned()]
}

fn default_prefix() -> String {
    "stride".to_owned()
}

/// `[transport]` section of a stride config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransportConfig {
    /// "peer" (default) or "client".
    #[serde(default)]
    pub mode: SessionMode,
    /// zenoh endpoints to listen on (peer mode only). Default
    /// `["tcp/127.0.0.1:7447"]`; an empty list listens nowhere.
    #[serde(default = "default_listen")]
    pub listen: Vec<String>,
    /// zenoh endpoints to connect to (a bridge on another host, a router).
    #[serde(default)]
    pub connect: Vec<String>,
    /// UDP multicast scouting (default off: peers are found only through
    /// `listen`/`connect`).
    #[serde(default)]
    pub multicast_scouting: bool,
    /// First key segment, default "stride": keys are `<key_prefix>/<id>/...`.
    #[serde(default = "default_prefix")]
    pub key_prefix: String,
}

impl Default for TransportConfig {
    fn default() -> Self {
        Self {
            mode: SessionMode::Peer,
            listen: default_listen(),
            connect: Vec::new(),
            multicast_scouting: false,
            key_prefix: default_prefix(),
        }
    }
}

impl TransportConfig {
    /// The zenoh configuration this stands for. Everything that could open a
    /// socket is set explicitly, so nothing listens beyond what is listed.
    pub fn zenoh_config(&self) -> Result<zenoh::Config, TransportError> {
        if self.key_prefix.is_empty() || self.key_prefix.contains(['*', '$', '?', '#']) {
            return Err(TransportError::Config(format!(
                "key_prefix {:?} is not a plain key",
                self.key_prefix
            )));
        }
        let mode = match self.mode {
            SessionMode::Peer => "peer",
            SessionMode::Client => "client",
        };
        if self.mode == SessionMode::Client && self.connect.is_empty() {
            return Err(TransportError::Config(
                "client mode needs at least one `connect` endpoint".into(),
            ));
        }
        let listen: &[String] = match self.mode {
            SessionMode::Peer => &self.listen,
            SessionMode::Client => &[],
        };
        let mut c = zenoh::Config::default();
        let set = |c: &mut zenoh::Config, k: &str, v: String| {
            c.insert_json5(k, &v)
                .map_err(|e| TransportError::Config(format!("{k} = {v}: {e}")))
        };
        set(&mut c, "mode", js(mode))?;
        set(&mut c, "listen/endpoints", js(listen))?;
        set(&mut c, "connect/endpoints", js(&self.connect))?;
        set(
            &mut c,
            "scouting/multicast/enabled",
            js(&self.multicast_scouting),
        )?;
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

    /// Keys of robot instance `id` under this config's prefix.
    pub fn keys(&self, id: &str) -> Keys {
        Keys::new(&self.key_prefix, id)
    }
}

fn js<T: Serialize + ?Sized>(v: &T) -> String {
    serde_json::to_string(v).expect("plain values serialise")
}

/// Open a zenoh session from a [`TransportConfig`].
pub fn open_session(cfg: &TransportConfig) -> Result<zenoh::Session, TransportError> {
    zenoh::open(cfg.zenoh_config()?)
        .wait()
        .map_err(TransportError::zenoh)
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
        Self {
            root: format!("{prefix}/{id}"),
            id: id.to_owned(),
        }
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
        let c: TransportConfig =
            toml::from_str("mode = \"client\"\nconnect = [\"tcp/10.0.0.2:7447\"]").unwrap();
        assert_eq!(c.mode, SessionMode::Client);
        c.zenoh_config().unwrap();
        assert!(toml::from_str::<TransportConfig>("mode = \"router\"").is_err());
    }

    #[test]
    fn keys() {
        let k = TransportConfig::default().keys("point_foot");
        assert_eq!(k.state(), "stride/point_foot/state");
        assert_eq!(k.alive_bridge(), "stride/point_foot/alive/bridge");
    }
}
