//! `dpend serve`: the live browser view (crate `dpend-server`).

use crate::error::{note, say};
use clap::Args;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};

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
}

/// Serve until Ctrl-C.
pub fn serve(args: &ServeArgs) -> anyhow::Result<()> {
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
            dpend_server::AppState::default(),
            dpend_server::ctrl_c(),
        )
        .await?;
        note!("dpend serve: stopped");
        anyhow::Ok(())
    })?;
    Ok(())
}
