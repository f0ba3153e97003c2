//! `dpend serve`: the live browser view (crate `dpend-server`).

use crate::error::{note, say};
use clap::Args;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};

/// The controller the page starts with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerArg {
    /// None: the pendulum swings freely.
    Off,
    /// LQR about up-up, designed for the page's model (Q = diag(10, 10, 1, 1), R = I, discrete at 500 Hz).
    Lqr,
    /// Energy swing-up of the acrobot (--input elbow) or the pendubot (--input shoulder), with the public platform's gains, handing over to the LQR near the top.
    Swingup,
}

/// `dpend serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Port to listen on (0 picks a free one).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// Address to listen on; anything but a loopback address makes the page
    /// reachable from other machines (a warning is printed).
    #[arg(long, value_name = "ADDR", default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    pub bind: IpAddr,
    /// Also answer requests whose Host header names NAME (a DNS name or an
    /// IP address, no port; repeatable). Without it the server answers only
    /// to its own address (localhost, 127.0.0.1 and [::1] on a loopback
    /// address), which stops other web sites from reaching it through the
    /// browser by DNS rebinding.
    #[arg(long = "allow-host", value_name = "NAME")]
    pub allow_host: Vec<dpend_server::HostName>,
    /// Also let pages from ORIGIN (scheme://host[:port], or null) open the
    /// WebSocket (repeatable). Without it only the server's own page may.
    #[arg(long = "allow-origin", value_name = "ORIGIN")]
    pub allow_origin: Vec<dpend_server::Origin>,
    /// A lab rig's parameter file (YAML; see `dpend simulate --help`): the page offers its model (`rig`), conservative but for the page's damping b1, b2 (the rig's Coulomb friction is not used).
    #[arg(long, value_name = "FILE.yml")]
    pub params: Option<std::path::PathBuf>,
    /// The controller every page starts with (its switch changes it): off, LQR about up-up, or swing-up; sampled at 500 Hz, its torque held between samples.
    #[arg(long, value_enum, default_value_t = ControllerArg::Off)]
    pub controller: ControllerArg,
    /// The joints the controller drives: shoulder (a pendubot), elbow (an acrobot) or both.
    #[arg(long, value_enum, default_value_t = crate::control::InputArg::Both)]
    pub input: crate::control::InputArg,
    /// The controller's torque limit on each driven joint, N m, in (0, 1000] (default: none).
    #[arg(long, value_name = "N_M", allow_hyphen_values = true)]
    pub torque_limit: Option<f64>,
}

impl ServeArgs {
    /// The server's configuration from the flags (the limits are the
    /// defaults), and what to warn about the rig.
    ///
    /// # Errors
    /// A [`crate::error::UsageError`] for a bad parameter file.
    pub fn config(
        &self,
    ) -> Result<(dpend_server::ServerConfig, Vec<String>), crate::error::UsageError> {
        let (rig, warnings) = match &self.params {
            None => (None, Vec::new()),
            Some(path) => {
                let params = crate::scenario::read_params(path)?;
                let p = params.pendulum().map_err(|e| {
                    crate::error::UsageError(format!("--params {}: {e}", path.display()))
                })?;
                let mut w = p.warnings();
                if [params.b1, params.b2, params.cf1, params.cf2]
                    .iter()
                    .any(|&v| v != 0.0)
                {
                    w.push(format!(
                        "the rig's friction (b1 = {}, b2 = {} N m s/rad, cf1 = {}, cf2 = {} N m) is \
                         not used: the live view runs the rig conservative but for the page's \
                         damping b1, b2",
                        params.b1, params.b2, params.cf1, params.cf2
                    ));
                }
                (Some(p), w)
            }
        };
        use crate::control::InputArg;
        use dpend_server::protocol::{ControlInput, ControlMode, ControlSettings};
        let control = ControlSettings {
            mode: match self.controller {
                ControllerArg::Off => ControlMode::Off,
                ControllerArg::Lqr => ControlMode::Lqr,
                ControllerArg::Swingup => ControlMode::Swingup,
            },
            input: match self.input {
                InputArg::Shoulder => ControlInput::Shoulder,
                InputArg::Elbow => ControlInput::Elbow,
                InputArg::Both => ControlInput::Both,
            },
            limit: self.torque_limit,
        };
        if control.validate().is_err() {
            return Err(crate::error::UsageError(format!(
                "--torque-limit must be a finite number of N m in (0, {}], got {}",
                dpend_server::protocol::MAX_TORQUE_LIMIT,
                self.torque_limit.unwrap_or(f64::NAN)
            )));
        }
        Ok((
            dpend_server::ServerConfig {
                allow_hosts: self.allow_host.clone(),
                allow_origins: self.allow_origin.clone(),
                rig,
                control,
                ..dpend_server::ServerConfig::default()
            },
            warnings,
        ))
    }
}

/// Serve until Ctrl-C.
pub fn serve(args: &ServeArgs) -> anyhow::Result<()> {
    let (config, warnings) = args.config()?;
    for w in warnings {
        note!("warning: {w}");
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    rt.block_on(async {
        let addr = SocketAddr::new(args.bind, args.port);
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .map_err(|e| anyhow::anyhow!("cannot listen on {addr}: {e}"))?;
        let local = listener.local_addr()?;
        if let Some(w) = dpend_server::bind_warning(&local) {
            note!("{w}");
        }
        let host = match local.ip() {
            ip if ip.is_unspecified() => "127.0.0.1".to_owned(),
            IpAddr::V6(ip) => format!("[{ip}]"),
            IpAddr::V4(ip) => ip.to_string(),
        };
        say!(
            "dpend serve: open http://{host}:{}/  (Ctrl-C stops)",
            local.port()
        );
        dpend_server::serve(
            listener,
            dpend_server::AppState::with_config(config),
            dpend_server::ctrl_c(),
        )
        .await?;
        note!("dpend serve: stopped");
        anyhow::Ok(())
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        serve: ServeArgs,
    }

    fn parse(args: &[&str]) -> Result<ServeArgs, clap::Error> {
        Cli::try_parse_from(std::iter::once("serve").chain(args.iter().copied())).map(|c| c.serve)
    }

    #[test]
    fn allow_flags_reach_the_config() {
        let a = parse(&[
            "--allow-host",
            "Box.LAN",
            "--allow-host",
            "::1",
            "--allow-origin",
            "http://box.lan:8080/",
        ])
        .expect("valid");
        let (c, _) = a.config().expect("no rig");
        let hosts: Vec<String> = c.allow_hosts.iter().map(ToString::to_string).collect();
        assert_eq!(hosts, ["box.lan", "[::1]"]);
        assert_eq!(c.allow_origins[0].to_string(), "http://box.lan:8080");
        assert_eq!(c.limits, dpend_server::Limits::default());
        assert!(parse(&[])
            .expect("no flags")
            .config()
            .expect("no rig")
            .0
            .allow_hosts
            .is_empty());
    }

    #[test]
    fn controller_flags_reach_the_config() {
        use dpend_server::protocol::{ControlInput, ControlMode, ControlSettings};
        let (c, _) = parse(&[]).expect("no flags").config().expect("valid");
        assert_eq!(c.control, ControlSettings::default());
        let (c, _) = parse(&[
            "--controller",
            "lqr",
            "--input",
            "elbow",
            "--torque-limit",
            "6",
        ])
        .expect("valid")
        .config()
        .expect("valid");
        assert_eq!(
            c.control,
            ControlSettings {
                mode: ControlMode::Lqr,
                input: ControlInput::Elbow,
                limit: Some(6.0),
            }
        );
        for bad in ["-1", "0", "1e6", "inf", "NaN"] {
            let e = parse(&["--torque-limit", bad])
                .map_err(|e| e.to_string())
                .and_then(|a| a.config().map_err(|e| e.to_string()))
                .expect_err(bad);
            assert!(
                e.contains("--torque-limit") && e.contains("(0, 1000]"),
                "{bad}: {e}"
            );
        }
        assert!(parse(&["--controller", "pid"]).is_err());
    }

    #[test]
    fn bad_names_and_origins_name_the_flag() {
        for (args, flag) in [
            (["--allow-host", "box.lan:8080"], "--allow-host"),
            (["--allow-host", "a/b"], "--allow-host"),
            (["--allow-origin", "box.lan"], "--allow-origin"),
            (["--allow-origin", "http://box.lan/path"], "--allow-origin"),
        ] {
            let e = parse(&args).expect_err("invalid").to_string();
            assert!(e.contains(flag) && e.contains(args[1]), "{e}");
        }
    }
}
