//! The daemon's I/O, each part behind a small interface the pipeline does
//! not see: the CAN readers ([`can_socket`] on SocketCAN, [`stdin_source`]
//! for candump lines on standard input), the frame writer as a J1939 node
//! that claims its address first ([`j1939_node`]), the
//! Zenoh session with its input subscribers and status queryable
//! ([`zenoh_io`]), the guard in front of Zenoh's TLS listeners
//! ([`guard`]), systemd notifications from a thread that may block
//! ([`notify`]), the descriptors the connection limits need ([`fd_limit`])
//! and large blocks returned to the system after a reload ([`memory`]).

pub mod can_socket;
pub mod fd_limit;
pub mod guard;
pub mod j1939_node;
pub mod memory;
pub mod notify;
pub mod stdin_source;
pub mod zenoh_io;
