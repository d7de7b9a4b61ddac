"""A fast MAVLink 2 codec for the byte links (the speed of UDP lockstep).

pymavlink's ``msg.pack`` costs ~10 µs and ``parse_buffer`` ~20 µs per message
(header objects, a byte-wise state machine, generic decode). Per message class
this module generates, on a link's first use of the class, straight-line code from its metadata
(``ordered_fieldnames``, ``array_lengths``, ``orders``, ``lengths``,
``unpacker``, ``crc_extra``), and produces exactly what pymavlink produces:

* :meth:`LinkCodec.encode`: header + ``struct``-packed payload with MAVLink 2's
  trailing-zero truncation + X.25 CRC with CRC_EXTRA (fastcrc's ``mcrf4xx`` when
  pymavlink uses it), the same message state afterwards (``_header``,
  ``_payload``, ``_msgbuf``, ``_crc``) and, as ``MAVLink.send`` does, the link's
  sequence number advanced. A link that signs falls back to pymavlink's pack.
* :func:`factory`: a constructor equal to ``cls(...)`` at half the cost, for
  the messages built every frame (HIL) and for the decoder.
* :func:`packer`: for a message that only travels as bytes (telemetry streams on a byte link), a
  function of the constructor's arguments that packs and truncates the payload at once and returns a
  :class:`Packed`; :meth:`LinkCodec.encode` adds header and CRC. No message object is built.
* :meth:`LinkCodec.parse`: whole unsigned MAVLink 2 frames are CRC-checked and
  unpacked here into the same pymavlink classes (get_type/get_msgId/get_seq/
  get_msgbuf work; ``_values`` additionally holds the field values in fieldnames
  order, which the GCS batches into Rerun columns). Anything unusual goes to pymavlink's
  ``parse_buffer``: signing enabled, a signed frame, MAVLink 1, unknown ids,
  garbage, a partial frame (a serial read) and everything after it, or bytes
  pymavlink still holds from an earlier partial frame. A frame of an id the dialect does not know
  (pymavlink's ``MAVLink_unknown``) is never passed on: without its CRC_EXTRA its CRC cannot be
  checked, so about one random 40-byte datagram in 250 would pass as one (see :attr:`LinkCodec.on_unknown`).
"""

from __future__ import annotations

import inspect
import struct

from mavlink_dialect.bindings import load

mavlink = load()
_mcrf4xx = getattr(mavlink, "mcrf4xx", None)  # None when pymavlink fell back to its pure-Python CRC
_new = object.__new__
_Header = mavlink.MAVLink_header
_Unknown = mavlink.MAVLink_unknown  # what parse_buffer returns for an id the dialect does not know
_head6 = struct.Struct("<6B").pack  # len, incompat, compat, seq, sysid, compid
_crc_le = struct.Struct("<H").pack


def crc16(body, crc_extra: int) -> int:
    """X.25 CRC of ``body`` (the frame from the length byte on) then CRC_EXTRA, as pymavlink computes it."""
    if _mcrf4xx is not None:
        return _mcrf4xx(bytes((crc_extra,)), _mcrf4xx(body, 0xFFFF))
    x = mavlink.x25crc(body)
    x.accumulate(bytes((crc_extra,)))
    return x.crc


def _has_strings(cls) -> bool:
    return "char" in cls.fieldtypes


def _payload_fn(cls):
    """f(msg) -> unpadded payload bytes, the argument list of the class's generated ``pack``."""
    args = []
    for j, name in enumerate(cls.ordered_fieldnames):
        n = cls.array_lengths[j]
        ftype = cls.fieldtypes[cls.fieldnames.index(name)]
        if ftype == "char":
            args.append(f"m._{name}_raw" if n else f"m.{name}")
        elif n:
            args.extend(f"m.{name}[{k}]" for k in range(n))
        else:
            args.append(f"m.{name}")
    src = f"def payload(m, _pack=_pack):\n    return _pack({', '.join(args)})\n"
    ns = {"_pack": cls.unpacker.pack}
    exec(src, ns)  # noqa: S102 - generated from the dialect's own field tables
    return ns["payload"]


def _values_fn(cls):
    """f(unpacked wire tuple) -> field values in fieldnames order, as MAVLink.decode builds tlist."""
    lengths = cls.lengths
    items = []
    for order in cls.orders:
        size = lengths[order]
        tip = sum(lengths[:order])
        items.append(f"t[{tip}]" if size == 1 else f"list(t[{tip}:{tip + size}])")
    src = f"def values(t):\n    return ({', '.join(items)},)\n"
    ns: dict = {}
    exec(src, ns)  # noqa: S102
    return ns["values"]


def _builder_fn(cls):
    """f(unpacked wire tuple, header, msgbuf, crc) -> the message MAVLink.decode builds (no string fields),
    plus ``_values``; attribute stores in the order pymavlink's ``__init__`` and ``decode`` leave them."""
    lengths = cls.lengths
    lines = ["def build(t, hdr, mb, crc):", "    m = new__(cls__)", "    m._header = hdr", "    m._payload = mb[6:-2]",
             "    m._msgbuf = mb", "    m._crc = crc", "    m._fieldnames = fn__", "    m._type = type__",
             "    m._signed = False", "    m._link_id = None", "    m._instances = None",
             "    m._instance_field = if__", "    m._instance_offset = io__"]
    for k, (name, order) in enumerate(zip(cls.fieldnames, cls.orders)):
        size = lengths[order]
        tip = sum(lengths[:order])
        lines.append(f"    m.{name} = v{k} = " + (f"t[{tip}]" if size == 1 else f"list(t[{tip}:{tip + size}])"))
    lines += [f"    m._values = ({', '.join(f'v{k}' for k in range(len(cls.fieldnames)))},)", "    return m"]
    ns = {"new__": _new, "cls__": cls, "fn__": cls.fieldnames, "type__": cls.msgname, "if__": cls.instance_field,
          "io__": cls.instance_offset}
    exec("\n".join(lines) + "\n", ns)  # noqa: S102 - generated from the dialect's own field tables
    return ns["build"]


def _positional_decl(cls) -> str | None:
    """The parameter list of ``cls.__init__`` (its fields in order, with their defaults) for a generated
    builder, or None when the class has string fields or an unusual constructor (use the class itself)."""
    if _has_strings(cls):
        return None
    params = [p for p in inspect.signature(cls.__init__).parameters.values() if p.name != "self"]
    names = [p.name for p in params]
    if names != list(cls.fieldnames) or any(p.kind is not p.POSITIONAL_OR_KEYWORD for p in params):
        return None
    return ", ".join(n if p.default is p.empty else f"{n}={p.default!r}" for n, p in zip(names, params))


def factory(cls):
    """A callable equal to ``cls(*args)`` (positional, defaults as the class has them) at about half the
    cost: attribute stores in ``__init__``'s order instead of the generic ``__init__`` chain. Classes with
    string fields get ``cls`` itself. All messages of a class share one default header, as the in-process
    links share theirs: pymavlink never mutates a header, packing and links replace it.
    """
    decl = _positional_decl(cls)
    if decl is None:
        return cls
    names = list(cls.fieldnames)
    lines = [f"def make({decl}):", "    m__ = new__(cls__)", "    m__._header = hdr__", "    m__._payload = None",
             "    m__._msgbuf = bytearray()", "    m__._crc = None", "    m__._fieldnames = fn__",
             "    m__._type = type__", "    m__._signed = False", "    m__._link_id = None", "    m__._instances = None",
             "    m__._instance_field = if__", "    m__._instance_offset = io__"]
    lines += [f"    m__.{n} = {n}" for n in names] + ["    return m__"]
    ns = {"new__": _new, "cls__": cls, "hdr__": _Header(cls.id), "fn__": cls.fieldnames, "type__": cls.msgname,
          "if__": cls.instance_field, "io__": cls.instance_offset, "bytearray": bytearray}
    try:
        exec("\n".join(lines) + "\n", ns)  # noqa: S102 - generated from the dialect's own field tables
    except SyntaxError:  # a field named like a Python keyword
        return cls
    return ns["make"]


class Packed(tuple):
    """A message as (spec, payload): its packed, MAVLink 2-truncated payload (see :func:`packer`), ``spec``
    being (message id as 3 bytes, CRC_EXTRA as 1 byte, message class). A tuple: built without a call."""

    __slots__ = ()

    def __new__(cls, spec: tuple, payload: bytes):
        return tuple.__new__(cls, (spec, payload))

    @property
    def spec(self) -> tuple:
        return self[0]

    @property
    def payload(self) -> bytes:
        return self[1]

    def message(self):
        """The pymavlink message this payload stands for (what a signing link packs instead)."""
        cls = self.spec[2]
        build = _MESSAGE_BUILDERS.get(cls)
        if build is None:  # generated once per class: a signing link converts every streamed message
            build = _MESSAGE_BUILDERS[cls] = (factory(cls), _values_fn(cls))
        make, values = build
        payload = self.payload + bytes(cls.unpacker.size - len(self.payload))
        return make(*values(cls.unpacker.unpack(payload)))


#: message class -> (factory, wire-to-field values function), for :meth:`Packed.message`
_MESSAGE_BUILDERS: dict = {}


def packer(cls):
    """f(*args) -> :class:`Packed`, where ``args`` are what ``cls(*args)`` takes (positional, the class's
    defaults); the payload is the bytes ``cls(*args).pack(mav)`` frames. None for classes with string
    fields or an unusual constructor (build those as messages)."""
    decl = _positional_decl(cls)
    if decl is None:
        return None
    wire = []
    for j, name in enumerate(cls.ordered_fieldnames):
        wire.append(f"*{name}" if cls.array_lengths[j] else name)
    src = (f"def pack({decl}):\n    p__ = pack__({', '.join(wire)})\n"
           "    return new__(packed__, (spec__, p__.rstrip(b'\\x00') or p__[:1]))\n")
    msgid = cls.id
    ns = {"pack__": cls.unpacker.pack, "packed__": Packed, "new__": tuple.__new__,
          "spec__": (bytes((msgid & 0xFF, (msgid >> 8) & 0xFF, msgid >> 16)), bytes((cls.crc_extra,)), cls)}
    try:
        exec(src, ns)  # noqa: S102 - generated from the dialect's own field tables
    except SyntaxError:  # a field named like a Python keyword
        return None
    return ns["pack"]


def _enc_spec(cls):
    msgid = cls.id
    return (_payload_fn(cls), bytes((msgid & 0xFF, (msgid >> 8) & 0xFF, msgid >> 16)), bytes((cls.crc_extra,)),
            msgid)


def _dec_spec(cls):
    return (cls, bytes((cls.crc_extra,)), cls.unpacker.unpack, cls.unpacker.size, _values_fn(cls),
            None if _has_strings(cls) else _builder_fn(cls))


class LinkCodec:
    """Encoder/decoder bound to one link's pymavlink ``MAVLink`` object (seq, ids, signing, parse state).

    Per-class code is generated on a class's first use on this link (~1 ms; a link uses a few classes).
    """

    def __init__(self, mav):
        self.mav = mav
        self._enc: dict = {}
        self._dec: dict = {}
        self.fast = 0  # frames decoded here
        self.slow = 0  # parse_buffer hand-overs
        #: Called with each frame of an unknown id (dropped, not a message); None: counted as a bad frame.
        self.on_unknown = None

    # ------------------------------------------------------------- encode
    def encode(self, msg) -> bytes:
        """Wire bytes of ``msg`` (what ``msg.pack(mav)`` returns); advances ``mav.seq`` like ``MAVLink.send``."""
        mav = self.mav
        cls = msg.__class__
        if cls is Packed:
            if not mav.signing.sign_outgoing:  # header + payload + CRC (the frame pymavlink's pack makes)
                (id3, extra, _), payload = msg
                seq = mav.seq
                body = _head6(len(payload), 0, 0, seq, mav.srcSystem, mav.srcComponent) + id3 + payload
                buf = b"\xfd" + body + _crc_le(
                    _mcrf4xx(body + extra, 0xFFFF) if _mcrf4xx is not None else crc16(body, extra[0]))
                mav.seq = (seq + 1) & 0xFF
                mav.total_packets_sent += 1
                mav.total_bytes_sent += len(buf)
                return buf
            msg = msg.message()
            cls = msg.__class__
        spec = self._enc.get(cls)
        if spec is None:
            spec = self._enc[cls] = _enc_spec(cls) if mavlink.mavlink_map.get(cls.id) is cls else False
        seq = mav.seq
        if not spec or mav.signing.sign_outgoing:
            buf = msg.pack(mav)
        else:
            payload_fn, id3, extra, msgid = spec
            payload = payload_fn(msg)
            payload = payload.rstrip(b"\x00") or payload[:1]  # MAVLink 2 truncation (keeps >= 1 byte)
            mlen = len(payload)
            src, comp = mav.srcSystem, mav.srcComponent
            body = _head6(mlen, 0, 0, seq, src, comp) + id3 + payload
            crc = _mcrf4xx(extra, _mcrf4xx(body, 0xFFFF)) if _mcrf4xx is not None else crc16(body, extra[0])
            buf = b"\xfd" + body + _crc_le(crc)
            msg._payload = payload
            msg._header = _Header(msgid, 0, 0, mlen, seq, src, comp)
            msg._msgbuf = bytearray(buf)
            msg._crc = crc
        mav.seq = (seq + 1) & 0xFF
        mav.total_packets_sent += 1
        mav.total_bytes_sent += len(buf)
        return buf

    def encode_batch(self, msgs) -> list:
        """Wire bytes of each of ``msgs``, in order, exactly as :meth:`encode` gives them (sequence numbers
        and counters advance the same way), but without recording the packed state (``_header``,
        ``_payload``, ``_msgbuf``, ``_crc``) on the messages: for messages built to be sent and dropped,
        such as a HIL frame. About a third cheaper per message; anything :meth:`encode` treats specially
        (signing, a class seen for the first time, an unusual class) goes through :meth:`encode`."""
        mav = self.mav
        if mav.signing.sign_outgoing:
            return [self.encode(m) for m in msgs]
        enc = self._enc
        src, comp = mav.srcSystem, mav.srcComponent
        out = []
        fast = size = 0
        for m in msgs:
            cls = m.__class__
            if cls is Packed:  # a streamed payload, already packed and truncated
                (id3, extra, _), payload = m
            else:
                spec = enc.get(cls)
                if not spec:
                    out.append(self.encode(m))
                    continue
                payload_fn, id3, extra, _ = spec
                payload = payload_fn(m)
                payload = payload.rstrip(b"\x00") or payload[:1]  # MAVLink 2 truncation (keeps >= 1 byte)
            body = _head6(len(payload), 0, 0, mav.seq, src, comp) + id3 + payload
            crc = _mcrf4xx(extra, _mcrf4xx(body, 0xFFFF)) if _mcrf4xx is not None else crc16(body, extra[0])
            buf = b"\xfd" + body + _crc_le(crc)
            out.append(buf)
            mav.seq = (mav.seq + 1) & 0xFF
            fast += 1
            size += len(buf)
        mav.total_packets_sent += fast
        mav.total_bytes_sent += size
        return out

    # ------------------------------------------------------------- decode
    def decode(self, buf, i: int = 0, n: int | None = None):
        """One complete unsigned MAVLink 2 frame ``buf[i:i+n]`` -> message, None (bad CRC), or
        NotImplemented (unknown id: let pymavlink decide)."""
        mlen = buf[i + 1]
        if n is None:
            n = len(buf) - i
        msgid = buf[i + 7] | (buf[i + 8] << 8) | (buf[i + 9] << 16)
        spec = self._dec.get(msgid)
        if spec is None:
            cls = mavlink.mavlink_map.get(msgid)
            if cls is None:
                return NotImplemented
            spec = self._dec[msgid] = _dec_spec(cls)
        cls, extra, unpack, size, values_fn, build = spec
        frame = buf[i:i + n] if i or n != len(buf) else buf
        body = frame[1:10 + mlen]
        crc = _mcrf4xx(extra, _mcrf4xx(body, 0xFFFF)) if _mcrf4xx is not None else crc16(body, extra[0])
        if crc != frame[10 + mlen] | (frame[11 + mlen] << 8):
            return None
        payload = body[9:]
        if mlen < size:
            payload += bytes(size - mlen)  # MAVLink 2 trims trailing zeros
        elif mlen > size:
            payload = payload[:size]
        msgbuf = bytearray(frame)
        header = _Header(msgid, 0, frame[3], mlen, frame[4], frame[5], frame[6])
        if build is not None:
            return build(unpack(payload), header, msgbuf, crc)
        # String fields: the class's own __init__ does the bytes -> str handling.
        m = cls(*[v.rstrip(b"\x00") if v.__class__ is bytes else v for v in values_fn(unpack(payload))])
        m._signed = False
        m._msgbuf = msgbuf
        m._payload = msgbuf[6:-2]  # sic: what MAVLink.decode stores
        m._crc = crc
        m._header = header
        return m

    def parse(self, data: bytes, on_message, on_bad) -> None:
        """Decode ``data`` (one read or datagram); ``on_message(m)`` per message, ``on_bad()`` per bad frame
        (and per frame of an unknown id unless :attr:`on_unknown` takes those)."""
        mav = self.mav
        if mav.signing.secret_key is not None or mav.buf_index < len(mav.buf) or mav.callback is not None:
            self._slow(data, on_message, on_bad)
            return
        i, n = 0, len(data)
        decode = self.decode
        good = 0
        while i < n:
            if data[i] != 0xFD or i + 3 > n or data[i + 2]:
                break  # not an unsigned MAVLink 2 frame without other incompat flags: pymavlink from here on
            ln = 12 + data[i + 1]
            if i + ln > n:
                break  # partial frame: pymavlink buffers it
            m = decode(data, i, ln)
            if m is NotImplemented:
                break
            if m is None:
                mav.total_packets_received += 1
                mav.total_receive_errors += 1
                on_bad()
            else:
                good += 1
                on_message(m)
            i += ln
        if good:
            self.fast += good
            mav.total_packets_received += good
        mav.total_bytes_received += i  # parse_char counts the rest itself
        if i < n:
            self._slow(data[i:] if i else data, on_message, on_bad)

    def _slow(self, data, on_message, on_bad) -> None:
        self.slow += 1
        try:
            msgs = self.mav.parse_buffer(data) or []
        except mavlink.MAVError:
            on_bad()  # with robust_parsing off; the links keep it on
            return
        for m in msgs:
            if m.__class__ is _Unknown:  # its CRC was not checked: random bytes, as far as anyone can tell
                if self.on_unknown is not None:
                    self.on_unknown(m)
                else:
                    on_bad()
            elif m.get_type() == "BAD_DATA":
                on_bad()
            else:
                on_message(m)

