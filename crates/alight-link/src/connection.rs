//! Opening a MAVLink connection from a connection string (`udpout:HOST:PORT`, `udpin:HOST:PORT`,
//! `tcpout:HOST:PORT`, `tcpin:HOST:PORT`, `serial:PORT:BAUD`, as the mavlink crate and pymavlink
//! spell them). A `udpout` to a loopback address also sends from loopback: the crate binds its
//! sending socket to every interface, and nothing of ours listens beyond loopback unless asked.

use crate::dialect::MavMessage;
use mavlink::{Connectable, Connection, UdpConfig, UdpMode};
use std::io;
use std::net::{ToSocketAddrs, UdpSocket};

/// Opens `address`.
///
/// # Errors
/// The crate's: an address it cannot parse (`AddrNotAvailable`), or one it cannot open.
pub fn open(address: &str) -> io::Result<Connection<MavMessage>> {
    if let Some(dest) = address.strip_prefix("udpout:") {
        let to = dest
            .to_socket_addrs()?
            .next()
            .ok_or_else(|| io::Error::new(io::ErrorKind::AddrNotAvailable, dest.to_string()))?;
        if to.ip().is_loopback() {
            let from = if to.is_ipv4() {
                "127.0.0.1:0"
            } else {
                "[::1]:0"
            };
            let socket = UdpSocket::bind(from)?;
            socket.connect(to)?;
            return UdpConfig::from_socket(socket, UdpMode::Udpout)?.connect::<MavMessage>();
        }
    }
    mavlink::connect::<MavMessage>(address)
}

/// A `udpin` on a free loopback port, and the port: the socket is bound before the port is
/// known, so that two callers at once never race for one port.
///
/// # Errors
/// The operating system's, when no loopback UDP socket can be bound.
pub fn udpin_loopback() -> io::Result<(Connection<MavMessage>, u16)> {
    let socket = UdpSocket::bind("127.0.0.1:0")?;
    let port = socket.local_addr()?.port();
    Ok((
        UdpConfig::from_socket(socket, UdpMode::Udpin)?.connect::<MavMessage>()?,
        port,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heartbeat::{header, heartbeat};
    use mavlink::MavConnection;

    #[test]
    fn a_loopback_udpout_reaches_a_loopback_udpin_and_hears_back_from_loopback() {
        // the crate binds the port given: pick a free one first
        let probe = UdpSocket::bind("127.0.0.1:0").unwrap();
        let port = probe.local_addr().unwrap().port();
        drop(probe);
        let server = open(&format!("udpin:127.0.0.1:{port}")).unwrap();
        let client = open(&format!("udpout:127.0.0.1:{port}")).unwrap();
        client.send(&header(7, 0), &heartbeat()).unwrap();
        let (h, m) = server.recv().unwrap();
        assert_eq!(h.system_id, 7);
        assert!(matches!(m, MavMessage::HEARTBEAT(_)));
        // the server answers the address it heard from
        server.send(&header(1, 0), &heartbeat()).unwrap();
        let (h, _) = client.recv().unwrap();
        assert_eq!(h.system_id, 1);
    }

    #[test]
    fn a_free_loopback_udpin_hears_a_udpout_to_its_port() {
        let (server, port) = udpin_loopback().unwrap();
        let (_other, other_port) = udpin_loopback().unwrap();
        assert_ne!(port, other_port);
        let client = open(&format!("udpout:127.0.0.1:{port}")).unwrap();
        client.send(&header(9, 0), &heartbeat()).unwrap();
        let (h, _) = server.recv().unwrap();
        assert_eq!(h.system_id, 9);
    }

    #[test]
    fn a_serial_port_carries_messages_both_ways() {
        use mavlink::{write_v2_msg, MavlinkReader, MavlinkVersion};
        use std::io::Write;
        // a pseudo-terminal pair stands for the cable: the autopilot's end is the master
        let master =
            rustix::pty::openpt(rustix::pty::OpenptFlags::RDWR | rustix::pty::OpenptFlags::NOCTTY)
                .unwrap();
        rustix::pty::grantpt(&master).unwrap();
        rustix::pty::unlockpt(&master).unwrap();
        let name = rustix::pty::ptsname(&master, Vec::new()).unwrap();
        let name = name.to_str().unwrap().to_string();
        // raw bytes on the master side, as a serial line carries them
        let mut t = rustix::termios::tcgetattr(&master).unwrap();
        t.make_raw();
        rustix::termios::tcsetattr(&master, rustix::termios::OptionalActions::Now, &t).unwrap();
        let mut autopilot = std::fs::File::from(master);
        let conn = open(&format!("serial:{name}:921600")).unwrap();
        let mut bytes = Vec::new();
        write_v2_msg(&mut bytes, header(1, 5), &heartbeat()).unwrap();
        autopilot.write_all(&bytes).unwrap();
        let (h, m) = conn.recv().unwrap();
        assert_eq!((h.system_id, h.sequence), (1, 5));
        assert!(matches!(m, MavMessage::HEARTBEAT(_)));
        conn.send(&header(1, 9), &heartbeat()).unwrap();
        let mut reader = MavlinkReader::new(autopilot);
        let (h, m): (_, MavMessage) = reader.read_message(MavlinkVersion::V2).unwrap();
        // the connection numbers its own messages; the ids are ours
        assert_eq!(
            (h.system_id, h.component_id),
            (1, crate::heartbeat::COMPONENT_ID)
        );
        assert!(matches!(m, MavMessage::HEARTBEAT(_)));
    }

    #[test]
    fn a_malformed_address_is_an_error() {
        for bad in [
            "udpout:nowhere",
            "carrier-pigeon:1",
            "udpout:127.0.0.1:notaport",
        ] {
            assert!(open(bad).is_err(), "{bad}");
        }
    }
}
