/* Framed set-point protocol: CRC, encoder, parser and the device (MCU) side. See framing.h. */
#include "ductus/firmware_link/framing.h"

uint16_t dl_crc16(const uint8_t* data, size_t n, uint16_t crc) {
    for (size_t i = 0; i < n; ++i) {
        crc = (uint16_t)(crc ^ (uint16_t)((uint16_t)data[i] << 8));
        for (int b = 0; b < 8; ++b) {
            /* Not a ?: of two casts: GCC at -O1 reports a false -Wconversion on that. */
            const uint16_t shifted = (uint16_t)(crc << 1);
            crc = (crc & 0x8000u) ? (uint16_t)(shifted ^ 0x1021u) : shifted;
        }
    }
    return crc;
}

size_t dl_encode(uint8_t seq, const uint8_t* payload, size_t payload_len, uint8_t* out, size_t cap) {
    const size_t len = payload_len + DL_FRAME_OVERHEAD;
    if (payload_len > DL_MAX_PAYLOAD || cap < len) return 0;
    out[0] = (uint8_t)len;
    out[1] = seq;
    for (size_t i = 0; i < payload_len; ++i) out[2 + i] = payload[i];
    const uint16_t crc = dl_crc16(out, payload_len + 2, 0xFFFFu);
    out[len - 3] = (uint8_t)(crc >> 8);
    out[len - 2] = (uint8_t)(crc & 0xFFu);
    out[len - 1] = DL_SYNC;
    return len;
}

/* Assigning a zeroed static keeps the C library out of the MCU side (and clang-tidy quiet). */
void dl_parser_init(dl_parser* p) {
    static const dl_parser zero;
    *p = zero;
}

dl_parse_result dl_parser_feed(dl_parser* p, uint8_t byte) {
    if (p->hunting) {
        if (byte == DL_SYNC) {
            p->hunting = 0;
            p->pos = 0;
        }
        return DL_PARSE_MORE;
    }
    if (p->pos == 0) {
        if (byte == DL_SYNC) return DL_PARSE_MORE; /* idle sync bytes between frames are allowed */
        if (byte < DL_FRAME_OVERHEAD || byte > DL_MAX_FRAME) {
            p->framing_errors++;
            p->hunting = 1;
            return DL_PARSE_ERROR;
        }
    }
    p->buf[p->pos++] = byte;
    const uint8_t len = p->buf[0];
    if (p->pos < len) return DL_PARSE_MORE;
    /* Complete: check sync and CRC. */
    p->pos = 0;
    if (p->buf[len - 1] != DL_SYNC) {
        p->framing_errors++;
        p->hunting = 1;
        return DL_PARSE_ERROR;
    }
    const uint16_t crc = dl_crc16(p->buf, (size_t)len - 3, 0xFFFFu);
    const uint16_t got = (uint16_t)(((uint16_t)p->buf[len - 3] << 8) | p->buf[len - 2]);
    if (crc != got) {
        p->crc_errors++;
        /* The frame ended on a sync byte, so the next byte starts a frame: no hunting needed. */
        return DL_PARSE_ERROR;
    }
    /* buf keeps the frame for the accessors until the next byte is fed. */
    return DL_PARSE_FRAME;
}

uint8_t dl_parser_seq(const dl_parser* p) { return p->buf[1]; }
const uint8_t* dl_parser_payload(const dl_parser* p) { return p->buf + 2; }
size_t dl_parser_payload_len(const dl_parser* p) { return (size_t)p->buf[0] - DL_FRAME_OVERHEAD; }

void dl_device_init(dl_device* d) {
    static const dl_device zero;
    *d = zero;
    dl_parser_init(&d->parser);
}

static void dl_reply(dl_device* d, dl_device_event* ev, int nak) {
    const uint8_t nak_byte = DL_NAK_BYTE;
    ev->reply_len = dl_encode(d->expected_seq, nak ? &nak_byte : NULL, nak ? 1u : 0u, ev->reply, sizeof ev->reply);
}

void dl_device_feed(dl_device* d, uint8_t byte, dl_device_event* ev) {
    ev->deliver = 0;
    ev->payload = NULL;
    ev->payload_len = 0;
    ev->reply_len = 0;
    const dl_parse_result r = dl_parser_feed(&d->parser, byte);
    if (r == DL_PARSE_MORE) return;
    if (r == DL_PARSE_ERROR) {
        if (!d->nak_sent) {
            d->nak_sent = 1;
            dl_reply(d, ev, 1);
        }
        return;
    }
    const uint8_t seq = dl_parser_seq(&d->parser);
    const uint8_t ahead = (uint8_t)(seq - d->expected_seq);
    if (ahead == 0) {
        d->expected_seq++;
        d->delivered++;
        d->nak_sent = 0;
        ev->deliver = 1;
        ev->payload = dl_parser_payload(&d->parser);
        ev->payload_len = dl_parser_payload_len(&d->parser);
        dl_reply(d, ev, 0);
    } else if (ahead >= 128u) {
        /* Behind: a retransmission of something already delivered (its ACK was lost). Re-acknowledge. */
        d->duplicates++;
        dl_reply(d, ev, 0);
    } else {
        /* Ahead: a frame went missing. Ask once for a retransmission from the expected sequence. */
        d->out_of_order++;
        if (!d->nak_sent) {
            d->nak_sent = 1;
            dl_reply(d, ev, 1);
        }
    }
}

static void put_u32(uint8_t* o, uint32_t v) {
    o[0] = (uint8_t)v;
    o[1] = (uint8_t)(v >> 8);
    o[2] = (uint8_t)(v >> 16);
    o[3] = (uint8_t)(v >> 24);
}
static uint32_t get_u32(const uint8_t* i) {
    return (uint32_t)i[0] | ((uint32_t)i[1] << 8) | ((uint32_t)i[2] << 16) | ((uint32_t)i[3] << 24);
}

size_t dl_setpoint_encode(const dl_setpoint* sp, uint8_t* out, size_t cap) {
    if (sp->joints > DL_MAX_JOINTS) return 0;
    const size_t n = 11u + 4u * sp->joints;
    if (cap < n) return 0;
    out[0] = DL_MSG_SETPOINT;
    put_u32(out + 1, sp->index);
    put_u32(out + 5, sp->t_us);
    out[9] = sp->pen;
    out[10] = sp->joints;
    for (uint8_t j = 0; j < sp->joints; ++j) put_u32(out + 11 + 4u * j, (uint32_t)sp->q[j]);
    return n;
}

int dl_setpoint_decode(const uint8_t* payload, size_t n, dl_setpoint* sp) {
    if (n < 11u || payload[0] != DL_MSG_SETPOINT) return 0;
    const uint8_t joints = payload[10];
    if (joints > DL_MAX_JOINTS || n != 11u + 4u * joints) return 0;
    sp->index = get_u32(payload + 1);
    sp->t_us = get_u32(payload + 5);
    sp->pen = payload[9];
    sp->joints = joints;
    for (uint8_t j = 0; j < joints; ++j) sp->q[j] = (int32_t)get_u32(payload + 11 + 4u * j);
    return 1;
}

size_t dl_executed_encode(const dl_executed* e, uint8_t* out, size_t cap) {
    if (cap < 6u) return 0;
    out[0] = DL_MSG_EXECUTED;
    put_u32(out + 1, e->index);
    out[5] = e->free_slots;
    return 6u;
}

int dl_executed_decode(const uint8_t* payload, size_t n, dl_executed* e) {
    if (n != 6u || payload[0] != DL_MSG_EXECUTED) return 0;
    e->index = get_u32(payload + 1);
    e->free_slots = payload[5];
    return 1;
}

static void put_u16(uint8_t* o, uint16_t v) {
    o[0] = (uint8_t)v;
    o[1] = (uint8_t)(v >> 8);
}
static uint16_t get_u16(const uint8_t* i) { return (uint16_t)((uint16_t)i[0] | (uint16_t)((uint16_t)i[1] << 8)); }

size_t dl_config_encode(const dl_config* c, uint8_t* out, size_t cap) {
    if (cap < DL_CONFIG_LEN) return 0;
    out[0] = DL_MSG_CONFIG;
    uint8_t* o = out + 1;
    for (uint8_t j = 0; j < DL_CONFIG_JOINTS; ++j, o += 16) {
        const dl_servo_cal* s = &c->joint[j];
        put_u32(o, (uint32_t)s->q0);
        put_u16(o + 4, s->pulse0);
        put_u32(o + 6, (uint32_t)s->q1);
        put_u16(o + 10, s->pulse1);
        put_u16(o + 12, s->pulse_min);
        put_u16(o + 14, s->pulse_max);
    }
    put_u16(o, c->pen_up);
    put_u16(o + 2, c->pen_down);
    return DL_CONFIG_LEN;
}

int dl_config_decode(const uint8_t* payload, size_t n, dl_config* c) {
    if (n != DL_CONFIG_LEN || payload[0] != DL_MSG_CONFIG) return 0;
    const uint8_t* i = payload + 1;
    for (uint8_t j = 0; j < DL_CONFIG_JOINTS; ++j, i += 16) {
        dl_servo_cal* s = &c->joint[j];
        s->q0 = (int32_t)get_u32(i);
        s->pulse0 = get_u16(i + 4);
        s->q1 = (int32_t)get_u32(i + 6);
        s->pulse1 = get_u16(i + 10);
        s->pulse_min = get_u16(i + 12);
        s->pulse_max = get_u16(i + 14);
        if (s->q0 == s->q1 || s->pulse_min >= s->pulse_max || s->pulse0 == s->pulse1) return 0;
    }
    c->pen_up = get_u16(i);
    c->pen_down = get_u16(i + 2);
    return 1;
}

size_t dl_status_encode(const dl_status* s, uint8_t* out, size_t cap) {
    if (cap < DL_STATUS_LEN) return 0;
    out[0] = DL_MSG_STATUS;
    put_u32(out + 1, s->program_id);
    out[5] = s->flags;
    put_u32(out + 6, s->executed);
    return DL_STATUS_LEN;
}

int dl_status_decode(const uint8_t* payload, size_t n, dl_status* s) {
    if (n != DL_STATUS_LEN || payload[0] != DL_MSG_STATUS) return 0;
    s->program_id = get_u32(payload + 1);
    s->flags = payload[5];
    s->executed = get_u32(payload + 6);
    return 1;
}
