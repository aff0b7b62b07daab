/* ogm_err.c - names and texts of the shared error codes */
#include "ogm_err.h"

const char *ogm_strerror(int err)
{
	switch (err) {
#define OGM_ERR_TEXT_(name, value, text)                                       \
	case value:                                                            \
		return text;
		OGM_ERR_TABLE(OGM_ERR_TEXT_)
#undef OGM_ERR_TEXT_
	}
	return "unknown error";
}

const char *ogm_errname(int err)
{
	switch (err) {
#define OGM_ERR_NAME_(name, value, text)                                       \
	case value:                                                            \
		return #name;
		OGM_ERR_TABLE(OGM_ERR_NAME_)
#undef OGM_ERR_NAME_
	}
	return "OGM_ERR_UNKNOWN";
}
