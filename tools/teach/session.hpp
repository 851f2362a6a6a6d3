#pragma once
/// @file
/// `kitt-teach session`: an interactive console (GNU readline: line editing, history) with the
/// commands of kitt-teach, one at a time with its reply. A compact status line (from the status
/// channels heard since the last command) is printed before each prompt. STOP: a space typed on
/// an empty line, Ctrl-C (at the prompt or while a command waits for its reply), or the word
/// `stop`. Leaving (`quit`, `exit`, end of input) sends STOP first, so the arm is never left
/// moving. Without a terminal (input from a pipe or a file) it reads the lines as they come.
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

/// Runs the console on stdin/stdout; every command waits for its reply up to @p timeout_s.
/// Returns 0, or kExitNoReply when the STOP sent on leaving was not answered.
int runSession(TeachNode& node, double timeout_s);

}  // namespace kitt::teach
