# owned by the transport work; placeholder until it lands
