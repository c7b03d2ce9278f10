/* The FMI 2 logger of one slave: formats the FMU's variadic message (FMI 2.0 2.1.5,
 * fmi2CallbackLogger) and passes the text to that slave's Python callback, found through the
 * instance's componentEnvironment. fmpy's proxy (fmpy.logging.addLoggerProxy) keeps a single
 * callback for the whole process: with two FMI 2 slaves every message went to the last one set
 * up, and once that slave was gone the next message called freed memory. */
#include <stdarg.h>
#include <stdio.h>

typedef void (*bg_text_logger)(void *env, const char *instance, int status, const char *category,
                               const char *message);

void bg_fmi2_log(void *env, const char *instance, int status, const char *category, const char *message, ...) {
    char text[4096];
    va_list args;
    if (env == NULL) return;
    va_start(args, message);
    vsnprintf(text, sizeof text, message != NULL ? message : "", args);
    va_end(args);
    ((bg_text_logger)env)(NULL, instance, status, category, text);
}
