#pragma once
/// @file
/// `kitt-teach session`: an interactive console (GNU readline: line editing, history) with the
/// commands of kitt-teach, one at a time with its reply. On a terminal the prompt carries a
/// compact status line that follows the bus while the prompt waits (readline's callback
/// interface in a select() loop on the keyboard and the bus, refreshed at 5 Hz when it
/// changes). STOP: Esc (a lone Esc: the bytes of an escape sequence, arrow keys or Alt-x, come
/// within 50 ms of it and go to readline), a space typed on an empty line, Ctrl-C (at the
/// prompt or while a command waits for its reply), or the word `stop`. Leaving (`quit`,
/// `exit`, end of input) sends STOP first, so the arm is never left moving. Without a terminal
/// (input from a pipe or a file) it reads the lines as they come, a status line before each.
///
/// RT-safe: no (tool code).

#include <string>

#include "teach.hpp"
#include "teach_node.hpp"

namespace kitt::teach {

/// One line of the state heard on the bus, e.g. "controller EXECUTE ee v2 1.25 s, |f_e| 3.1 N
/// on link_4 | learner idle, ee v2 | simulator following".
std::string statusLine(const BusSnapshot& bus);

/// True for the words that end a session ("quit", "exit").
bool isQuit(const std::string& line);

/// What the console does with the bytes typed at the prompt and not yet decided on.
struct KeyDecision {
  bool stop = false;        ///< send STOP (a lone Esc)
  std::string to_readline;  ///< bytes for readline's line editing
};

/// Decides on @p pending (emptied of what is decided). @p quiet: no byte came within the
/// escape-sequence wait after them. A lone Esc that stays alone is STOP; an Esc with more bytes
/// (an arrow key's "\x1b[A", Alt-b's "\x1bb") goes to readline whole; a lone Esc not yet quiet
/// waits; anything else goes to readline.
KeyDecision decideKeys(std::string& pending, bool quiet);

/// The prompt: "[STATUS] kitt> ", STATUS = statusLine() cut ("...") to leave 24 columns of a
/// terminal @p width wide for typing (@p width <= 0: not cut).
std::string statusPrompt(const BusSnapshot& bus, int width);

/// Runs the console on stdin/stdout; every command waits for its reply up to @p timeout_s.
/// Returns 0, or kExitNoReply when the STOP sent on leaving was not answered.
int runSession(TeachNode& node, double timeout_s);

}  // namespace kitt::teach
