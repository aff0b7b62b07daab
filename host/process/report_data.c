/* report_data.c - the report's data files as scripts (see report_data.h) */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <openssl/evp.h> // EVP_EncodeBlock

#include "common/errmsg.h" // ogm_errmsg_set
#include "ogm_err.h"
#include "process/report_data.h"

/* IEEE binary16 bits of x, rounded to nearest even. */
static unsigned short half(float x)
{
	uint32_t b, sign, mant;
	int exp;

	memcpy(&b, &x, 4);
	sign = (b >> 16) & 0x8000;
	exp = (int)((b >> 23) & 0xff) - 127 + 15;
	mant = b & 0x7fffff;
	if (((b >> 23) & 0xff) == 0xff) /* inf, NaN */
		return (unsigned short)(sign | 0x7c00 | (mant ? 0x200 : 0));
	if (exp >= 31)
		return (unsigned short)(sign | 0x7c00);
	if (exp <= 0) { /* subnormal or zero */
		if (exp < -10)
			return (unsigned short)sign;
		mant |= 0x800000;
		uint32_t shift = (uint32_t)(14 - exp);
		uint32_t h = mant >> shift, rem = mant & ((1u << shift) - 1),
		         half = 1u << (shift - 1);
		if (rem > half || (rem == half && (h & 1)))
			h++;
		return (unsigned short)(sign | h);
	}
	uint32_t h = ((uint32_t)exp << 10) | (mant >> 13);
	uint32_t rem = mant & 0x1fff;
	if (rem > 0x1000 || (rem == 0x1000 && (h & 1)))
		h++; /* may carry into the exponent: still correct */
	return (unsigned short)(sign | h);
}

/* The bytes as base64 into f, in chunks (EVP_EncodeBlock has no streaming
 * state; 3-byte multiples keep the chunks concatenable). */
static void put_b64(FILE *f, const unsigned char *p, size_t n)
{
	unsigned char out[4 * 3072 / 3 + 1];

	while (n > 0) {
		size_t k = n < 3072 ? n : 3072;
		int w = EVP_EncodeBlock(out, p, (int)k);
		fwrite(out, 1, (size_t)w, f);
		p += k;
		n -= k;
	}
}

static int finish(FILE *f, const char *path, char *msg, size_t len)
{
	int bad = ferror(f);

	if (fclose(f) || bad)
		return ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: %s", path,
		                      strerror(errno ? errno : EIO));
	return OGM_OK;
}

/* `ogmData("KEY", ` with KEY as a JSON string (keys are ours, but
 * encoding them keeps the file valid whatever they are). */
static FILE *open_data(const char *path, const char *key, char *msg, size_t len,
                       int *err)
{
	FILE *f = fopen(path, "w");
	json_t *k;
	char *ks;

	if (!f) {
		*err = ogm_errmsg_set(msg, len, OGM_ERR_IO, "%s: %s", path,
		                      strerror(errno));
		return NULL;
	}
	k = json_string(key);
	ks = k ? json_dumps(k, JSON_ENCODE_ANY) : NULL;
	fprintf(f, "ogmData(%s, ", ks ? ks : "\"\"");
	free(ks);
	json_decref(k);
	return f;
}

int report_data_floats(const char *path, const char *key, const float *v,
                       size_t n, enum report_data_dtype t, char *msg,
                       size_t len)
{
	int err = OGM_OK;
	FILE *f = open_data(path, key, msg, len, &err);
	size_t w = t == REPORT_DATA_F16 ? 2 : 4;
	unsigned char *buf;

	if (!f)
		return err;
	buf = malloc(n * w + 1);
	if (!buf) {
		fclose(f);
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM, "%s: %zu values",
		                      path, n);
	}
	for (size_t i = 0; i < n; i++) {
		uint32_t b;
		if (t == REPORT_DATA_F16)
			b = half(v[i]);
		else
			memcpy(&b, &v[i], 4);
		for (size_t k = 0; k < w; k++) /* little-endian on any host */
			buf[i * w + k] = (unsigned char)(b >> (8 * k));
	}
	fprintf(f, "{\"dtype\": \"%s\", \"n\": %zu, \"b64\": \"",
	        t == REPORT_DATA_F16 ? "f16" : "f32", n);
	put_b64(f, buf, n * w);
	fprintf(f, "\"});\n");
	free(buf);
	return finish(f, path, msg, len);
}

int report_data_json(const char *path, const char *key, const json_t *j,
                     char *msg, size_t len)
{
	int err = OGM_OK;
	FILE *f = open_data(path, key, msg, len, &err);

	if (!f)
		return err;
	/* JSON_ESCAPE_SLASH: no "</script>" can appear, whatever a name holds */
	if (json_dumpf(j, f,
	               JSON_ENCODE_ANY | JSON_COMPACT | JSON_ESCAPE_SLASH |
	                       JSON_REAL_PRECISION(9)))
		fprintf(f, "null");
	fprintf(f, ");\n");
	return finish(f, path, msg, len);
}
