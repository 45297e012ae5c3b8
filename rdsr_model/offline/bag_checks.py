# Copyright 2026 rdsr_model developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Integrity of stored bags: the checks each storage format allows.

MCAP chunks carry a CRC-32 of their records (0 means none). rosbags writes none, so
:func:`add_mcap_chunk_crcs` fills them in after writing, and rosbags verifies them on reading
wherever they are set. SQLite has no checksums; :func:`sqlite_quick_check` compares the file's
size with its header (a truncated file reads as zeros, silently) and runs SQLite's own
structural check. The message counts of metadata.yaml are compared by the reader.
"""

from __future__ import annotations

import sqlite3
import struct
import zlib
from contextlib import closing
from pathlib import Path

MAGIC = b'\x89MCAP0\r\n'
MESSAGE, CHUNK, DATA_END, PADDING = 0x05, 0x06, 0x0F, 0x80   # 0x80-0xFF: user opcodes


def _records(data: bytes | bytearray):
    """Yield (opcode, offset of the body, body length) of every record in the data section."""
    if data[:8] != MAGIC:
        raise ValueError('not an MCAP file (bad magic)')
    at = 8
    while at + 9 <= len(data):
        opcode, length = data[at], struct.unpack_from('<Q', data, at + 1)[0]
        body = at + 9
        if body + length > len(data):
            raise ValueError(f'record at offset {at} runs past the end of the file')
        if opcode == DATA_END:
            return
        yield opcode, body, length
        at = body + length


def _chunks(data: bytes | bytearray):
    """Yield (offset of the CRC field, compression, records) of every chunk in the data section."""
    for opcode, body, length in _records(data):
        if opcode == CHUNK:
            size = struct.unpack_from('<I', data, body + 28)[0]
            compression = bytes(data[body + 32: body + 32 + size]).decode('ascii', 'replace')
            start = body + 32 + size + 8
            yield body + 24, compression, data[start: body + length]


def add_mcap_chunk_crcs(path: str | Path) -> int:
    """Write the CRC-32 of each uncompressed chunk whose CRC is unset; return how many."""
    path = Path(path)
    data = bytearray(path.read_bytes())
    filled = 0
    for crc_at, compression, records in _chunks(data):
        if not compression and not struct.unpack_from('<I', data, crc_at)[0]:
            struct.pack_into('<I', data, crc_at, zlib.crc32(records))
            filled += 1
    path.write_bytes(data)
    return filled


def blank_damaged_chunks(path: str | Path) -> int:
    """
    Empty the uncompressed chunks whose records do not match their CRC; return how many.

    The records become one padding record of a user opcode (which readers skip) of the same
    size, with its CRC, so every offset in the file stays valid and the chunk reads as holding
    no messages.
    """
    path = Path(path)
    data = bytearray(path.read_bytes())
    blanked = 0
    for crc_at, compression, records in _chunks(data):
        crc = struct.unpack_from('<I', data, crc_at)[0]
        if compression or not crc or zlib.crc32(records) == crc:
            continue
        if len(records) < 9:
            raise ValueError(f'damaged chunk at offset {crc_at - 33} is too short to blank')
        padding = bytes([PADDING]) + struct.pack('<Q', len(records) - 9) + bytes(len(records) - 9)
        start = crc_at + 4
        start += 4 + struct.unpack_from('<I', data, start)[0] + 8
        data[start: start + len(records)] = padding
        struct.pack_into('<I', data, crc_at, zlib.crc32(padding))
        blanked += 1
    path.write_bytes(data)
    return blanked


def mcap_records_without_crc(path: str | Path) -> int:
    """
    Count what of an MCAP file no CRC covers: chunks without one, and messages outside chunks.

    Damage there goes unnoticed (rosbag2's ``fastwrite`` preset writes no chunks at all).
    """
    data = Path(path).read_bytes()
    loose = sum(opcode == MESSAGE for opcode, _, _ in _records(data))
    return loose + sum(not struct.unpack_from('<I', data, at)[0] for at, _, _ in _chunks(data))


def sqlite_quick_check(path: str | Path) -> str:
    """Return 'ok', or the first complaint: a size the header does not announce, or SQLite's."""
    with open(path, 'rb') as file:
        header = file.read(100)
        size = file.seek(0, 2)
    if len(header) < 100 or not header.startswith(b'SQLite format 3\x00'):
        return 'not an SQLite 3 file'
    page_size = struct.unpack_from('>H', header, 16)[0]
    page_size = 65536 if page_size == 1 else page_size
    pages, counter, valid_for = (struct.unpack_from('>I', header, at)[0] for at in (28, 24, 92))
    if size % page_size or (counter == valid_for and size != pages * page_size):
        return f'{size} bytes, but the header announces {pages} pages of {page_size} bytes'
    try:
        with closing(sqlite3.connect(f'file:{path}?mode=ro', uri=True)) as db:
            return str(db.execute('PRAGMA quick_check').fetchone()[0])
    except sqlite3.DatabaseError as err:
        return str(err)
