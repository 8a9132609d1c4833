//! Streaming the image to tev, the HDR viewer pbrt-v4 users watch renders
//! in, over its TCP protocol: one `CreateImage` packet, then an
//! `UpdateImageV3` packet with the whole linear RGB image after passes.
//!
//! Packets are `u32` total length (including itself), `u8` type, then the
//! payload: booleans as one byte, strings NUL-terminated, integers and
//! floats little-endian.

use std::io::Write;
use std::net::TcpStream;

const CREATE_IMAGE: u8 = 4;
const UPDATE_IMAGE_V3: u8 = 6;

/// A connection to a tev instance showing one image.
pub struct Tev {
    stream: TcpStream,
    name: String,
    width: u32,
    height: u32,
}

fn string(b: &mut Vec<u8>, s: &str) {
    b.extend_from_slice(s.as_bytes());
    b.push(0);
}

fn packet(kind: u8, body: &[u8], extra: &[u8]) -> Vec<u8> {
    let len = (4 + 1 + body.len() + extra.len()) as u32;
    let mut p = Vec::with_capacity(len as usize);
    p.extend_from_slice(&len.to_le_bytes());
    p.push(kind);
    p.extend_from_slice(body);
    p.extend_from_slice(extra);
    p
}

/// Checks a `--display-server` value: HOST:PORT that resolves to an address.
/// A viewer that is not running is only a warning later; a value that can
/// never be an address is an argument error now.
pub fn parse_address(s: &str) -> Result<String, String> {
    use std::net::ToSocketAddrs;
    match s.to_socket_addrs().map(|mut a| a.next()) {
        Ok(Some(_)) => Ok(s.to_string()),
        Ok(None) => Err(format!("`{s}` resolves to no address")),
        Err(e) => Err(format!(
            "`{s}` is not HOST:PORT ({e}); tev listens on e.g. 127.0.0.1:14158"
        )),
    }
}

/// How long a display server may take to accept the connection or an update.
const WAIT: std::time::Duration = std::time::Duration::from_secs(5);

/// The first address `addr` (`host:port`) names.
fn resolve(addr: &str) -> std::io::Result<std::net::SocketAddr> {
    use std::net::ToSocketAddrs;
    addr.to_socket_addrs()?.next().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!("`{addr}` names no address"),
        )
    })
}

impl Tev {
    /// Connects to `addr` (`host:port`, tev listens on 14158 by default) and
    /// creates an RGB image `name` of the given size.
    pub fn connect(addr: &str, name: &str, width: u32, height: u32) -> std::io::Result<Tev> {
        let mut stream = TcpStream::connect_timeout(&resolve(addr)?, WAIT)?;
        stream.set_nodelay(true)?;
        // A viewer that stops reading must not stall the render: the pass
        // time-out does not time the loop's work between passes.
        stream.set_write_timeout(Some(WAIT))?;
        let mut b = Vec::new();
        b.push(1); // grab focus
        string(&mut b, name);
        b.extend_from_slice(&(width as i32).to_le_bytes());
        b.extend_from_slice(&(height as i32).to_le_bytes());
        b.extend_from_slice(&3i32.to_le_bytes());
        for c in ["R", "G", "B"] {
            string(&mut b, c);
        }
        stream.write_all(&packet(CREATE_IMAGE, &b, &[]))?;
        Ok(Tev {
            stream,
            name: name.to_string(),
            width,
            height,
        })
    }

    /// Sends the whole image (linear RGB, row-major from the top).
    pub fn update(&mut self, rgb: &[[f32; 3]]) -> std::io::Result<()> {
        let mut b = Vec::new();
        b.push(0); // do not grab focus on every pass
        string(&mut b, &self.name);
        b.extend_from_slice(&3i32.to_le_bytes());
        for c in ["R", "G", "B"] {
            string(&mut b, c);
        }
        for v in [0, 0, self.width as i32, self.height as i32] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for offset in [0i64, 1, 2] {
            b.extend_from_slice(&offset.to_le_bytes());
        }
        for _ in 0..3 {
            b.extend_from_slice(&3i64.to_le_bytes());
        }
        let mut data = Vec::with_capacity(rgb.len() * 12);
        for p in rgb {
            for c in p {
                data.extend_from_slice(&c.to_le_bytes());
            }
        }
        self.stream.write_all(&packet(UPDATE_IMAGE_V3, &b, &data))
    }
}
