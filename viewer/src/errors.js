// Collects every console error and warning, uncaught exception and unhandled rejection of the
// page, so that the page can show them and the tests can read them from the DOM (imported first).
export const problems = [];

for (const level of ['error', 'warn']) {
  const original = console[level].bind(console);
  console[level] = (...args) => {
    problems.push({ level, message: args.map((a) => (a instanceof Error ? a.stack || a.message : String(a))).join(' ') });
    original(...args);
  };
}
window.addEventListener('error', (event) => {
  problems.push({ level: 'error', message: `${event.message} (${event.filename}:${event.lineno})` });
});
window.addEventListener('unhandledrejection', (event) => {
  problems.push({ level: 'error', message: `unhandled rejection: ${event.reason}` });
});
