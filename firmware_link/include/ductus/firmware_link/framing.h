/* Framed set-point protocol (DESIGN §7), shared by the host (C++) and the MCU (this plain C, no
 * allocation, no I/O: it can be flashed as-is).
 *
 * Frame:  [len][seq][payload ...][crc_hi][crc_lo][0x7E]
 *   len   total frame length in bytes, DL_FRAME_OVERHEAD + payload length (5 … DL_MAX_FRAME)
 *   seq   8-bit sequence number (wraps at 256)
 *   crc   CRC-16/CCITT (poly 0x1021, init 0xFFFF) over len, seq and payload, big-endian
 *   0x7E  sync byte: after any error the receiver discards bytes up to the next sync byte
 *
 * Host → device frames carry one message each, sequenced. Device → host frames carry in `seq` the
 * next sequence number the device expects (a cumulative acknowledgement); an empty payload is an
 * ACK, a payload of exactly DL_NAK_BYTE is a NAK (retransmit from `seq`), any other payload is an
 * unsequenced device report.
 */
#ifndef DUCTUS_FIRMWARE_LINK_FRAMING_H
#define DUCTUS_FIRMWARE_LINK_FRAMING_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define DL_SYNC 0x7Eu
#define DL_FRAME_OVERHEAD 5u
#define DL_MAX_FRAME 64u
#define DL_MAX_PAYLOAD (DL_MAX_FRAME - DL_FRAME_OVERHEAD)
#define DL_NAK_BYTE 0x15u

/* CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor ("123456789" → 0x29B1). */
uint16_t dl_crc16(const uint8_t* data, size_t n, uint16_t crc);

/* Writes one frame into out (capacity cap). Returns the frame length, or 0 if the payload is too
 * long or the buffer too small. */
size_t dl_encode(uint8_t seq, const uint8_t* payload, size_t payload_len, uint8_t* out, size_t cap);

/* Byte-wise frame parser, used by both sides. */
typedef struct dl_parser {
    uint8_t buf[DL_MAX_FRAME];
    uint8_t pos;
    uint8_t hunting; /* 1 after an error: discard until a sync byte */
    uint32_t crc_errors;
    uint32_t framing_errors;
} dl_parser;

typedef enum dl_parse_result {
    DL_PARSE_MORE = 0,  /* need more bytes */
    DL_PARSE_FRAME = 1, /* a valid frame is in the parser: dl_parser_seq/payload/len */
    DL_PARSE_ERROR = 2  /* a bad frame was dropped (CRC, length or missing sync); now hunting */
} dl_parse_result;

void dl_parser_init(dl_parser* p);
dl_parse_result dl_parser_feed(dl_parser* p, uint8_t byte);
uint8_t dl_parser_seq(const dl_parser* p);
const uint8_t* dl_parser_payload(const dl_parser* p);
size_t dl_parser_payload_len(const dl_parser* p);

/* The MCU side: accepts frames in order, exactly once, and produces the acknowledgement to send. */
typedef struct dl_device {
    dl_parser parser;
    uint8_t expected_seq;
    uint8_t nak_sent; /* one NAK per gap: set when a NAK went out, cleared by the next in-order frame */
    uint32_t delivered;
    uint32_t duplicates;
    uint32_t out_of_order;
} dl_device;

typedef struct dl_device_event {
    /* When deliver is 1, payload/payload_len is the next message, in order (valid until the next call). */
    int deliver;
    const uint8_t* payload;
    size_t payload_len;
    /* When reply_len > 0, send reply[0 .. reply_len) to the host. */
    uint8_t reply[DL_FRAME_OVERHEAD + 1];
    size_t reply_len;
} dl_device_event;

void dl_device_init(dl_device* d);
/* Feeds one received byte. Fills ev (always reset first). */
void dl_device_feed(dl_device* d, uint8_t byte, dl_device_event* ev);

/* Set-point message (payload of a host → device frame): type DL_MSG_SETPOINT, then little-endian
 * u32 index, u32 time in µs since the start, u8 pen (0 up, 1 down), u8 joint count n ≤ DL_MAX_JOINTS,
 * n × i32 joint values in micro-units (µm or µrad). */
#define DL_MSG_SETPOINT 0x01u
#define DL_MAX_JOINTS 6u
typedef struct dl_setpoint {
    uint32_t index;
    uint32_t t_us;
    uint8_t pen;
    uint8_t joints;
    int32_t q[DL_MAX_JOINTS];
} dl_setpoint;

/* Returns the encoded length, 0 if out is too small or joints > DL_MAX_JOINTS. */
size_t dl_setpoint_encode(const dl_setpoint* sp, uint8_t* out, size_t cap);
/* Returns 1 on success, 0 if the payload is not a well-formed set-point. */
int dl_setpoint_decode(const uint8_t* payload, size_t n, dl_setpoint* sp);

/* Device reports (payloads of device → host frames, unsequenced; the host keeps them for
 * take_reports()). Little-endian like the set-point.
 *  hello:    DL_MSG_HELLO, u8 protocol version, u8 joint count, u8 queue capacity, ASCII firmware name
 *            (sent once at boot, so a host that listens can tell which firmware it talks to)
 *  executed: DL_MSG_EXECUTED, u32 index of the last set-point whose time has come on the device, u8 free
 *            queue slots (sent periodically while a program runs; the basis for resumable arm plots) */
#define DL_MSG_HELLO 0x80u
#define DL_MSG_EXECUTED 0x81u
#define DL_PROTOCOL_VERSION 1u
typedef struct dl_executed {
    uint32_t index;
    uint8_t free_slots;
} dl_executed;
/* Returns the encoded length (6), 0 if out is too small. */
size_t dl_executed_encode(const dl_executed* e, uint8_t* out, size_t cap);
/* Returns 1 on success, 0 if the payload is not an executed report. */
int dl_executed_decode(const uint8_t* payload, size_t n, dl_executed* e);

/* Handshake and calibration (host → device messages, sequenced like set-points):
 *  hello request: the single byte DL_MSG_HELLO. Firmware that knows it answers with its hello report
 *            (above) before the acknowledgement.
 *  config:   DL_MSG_CONFIG, then per joint (DL_CONFIG_JOINTS): i32 q0, u16 pulse0, i32 q1, u16 pulse1,
 *            u16 pulse_min, u16 pulse_max (joints in micro-units, pulses in 0.5 µs units; the slope's sign
 *            is the direction), then u16 pen-up and u16 pen-down pulses (0.5 µs units). 37 bytes.
 *  config ack (device → host report): DL_MSG_CONFIG_ACK, u8 status (0 applied, 1 refused: a bad
 *            calibration), u16 CRC-16 of the config payload re-encoded from what the device now holds. */
#define DL_MSG_CONFIG 0x02u
#define DL_MSG_CONFIG_ACK 0x82u
#define DL_CONFIG_JOINTS 2u
#define DL_CONFIG_LEN 37u
typedef struct dl_servo_cal {
    int32_t q0;
    uint16_t pulse0;
    int32_t q1;
    uint16_t pulse1;
    uint16_t pulse_min;
    uint16_t pulse_max;
} dl_servo_cal;
typedef struct dl_config {
    dl_servo_cal joint[DL_CONFIG_JOINTS];
    uint16_t pen_up;
    uint16_t pen_down;
} dl_config;
/* Returns DL_CONFIG_LEN, 0 if out is too small. */
size_t dl_config_encode(const dl_config* c, uint8_t* out, size_t cap);
/* Returns 1 when the payload is a config message whose calibration is usable (per joint q0 ≠ q1,
 * pulse0 ≠ pulse1, pulse_min < pulse_max), 0 otherwise. */
int dl_config_decode(const uint8_t* payload, size_t n, dl_config* c);

/* Resumable plots (issue 22):
 *  program (host → device, sequenced): DL_MSG_PROGRAM, u32 program id (the host's hash of the whole
 *            set-point program), u8 flags. Sent before a program's first set-point. Flags 0: a new
 *            plot, the device forgets what it executed; DL_PROGRAM_RESUME: the same program continues,
 *            the device keeps its executed index when the id is the one it holds.
 *  status (device → host report, sent after the hello report when a hello is requested):
 *            DL_MSG_STATUS, u32 program id, u8 flags (DL_STATUS_EXECUTED: the index is valid,
 *            DL_STATUS_RUNNING: a program clock still runs), u32 index of the last set-point executed.
 *            Kept across a safe stop (link silence), so that a host that lost the link, or was killed,
 *            learns on reconnecting where the arm stopped; lost with a reset or a power cycle. */
#define DL_MSG_PROGRAM 0x03u
#define DL_MSG_STATUS 0x83u
#define DL_PROGRAM_RESUME 0x01u
#define DL_STATUS_EXECUTED 0x01u
#define DL_STATUS_RUNNING 0x02u
#define DL_PROGRAM_LEN 6u
#define DL_STATUS_LEN 10u
typedef struct dl_status {
    uint32_t program_id;
    uint8_t flags;
    uint32_t executed;
} dl_status;
/* Returns DL_STATUS_LEN, 0 if out is too small. */
size_t dl_status_encode(const dl_status* s, uint8_t* out, size_t cap);
/* Returns 1 on success, 0 if the payload is not a status report. */
int dl_status_decode(const uint8_t* payload, size_t n, dl_status* s);

#ifdef __cplusplus
}
#endif

#endif
