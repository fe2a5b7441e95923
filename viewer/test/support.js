// Shared by the browser tests and viewer/bench/load.js: `scenic` processes and the server's TCP
// protocol from node. (Not a test file: node --test is given the test files by name.)
import { spawn } from 'node:child_process';
import net from 'node:net';

// Starts `command`, resolves with its stdout's first match of `pattern`; the process is added to
// `processes` (to be stopped by the caller).
export function start(command, args, pattern, processes) {
  return new Promise((resolve, reject) => {
    const child = spawn(command, args, { stdio: ['ignore', 'pipe', 'pipe'] });
    processes.push(child);
    let out = '', err = '';
    child.stderr.on('data', (d) => { err += d; });
    child.stdout.on('data', (d) => {
      out += d;
      const m = pattern.exec(out);
      if (m) resolve({ child, match: m });
    });
    child.on('exit', (code) => reject(new Error(`${command} exited ${code}: ${out}${err}`)));
  });
}

// Requests on the server's TCP port (JSON lines), their replies in order.
export function tcpCall(port, requests) {
  return new Promise((resolve, reject) => {
    const socket = net.connect(port, '127.0.0.1');
    let buffer = '';
    const replies = [];
    socket.on('data', (d) => {
      buffer += d;
      for (let i; (i = buffer.indexOf('\n')) >= 0; buffer = buffer.slice(i + 1)) replies.push(JSON.parse(buffer.slice(0, i)));
      if (replies.length === requests.length) { socket.end(); resolve(replies); }
    });
    socket.on('error', reject);
    socket.write(requests.map((r) => JSON.stringify(r)).join('\n') + '\n');
  });
}
