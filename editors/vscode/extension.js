// Starts `hairc lsp` (the command in the setting hair.server.command) for .hair files.
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const [command, ...args] = vscode.workspace
    .getConfiguration("hair")
    .get("server.command", ["hairc", "lsp"]);
  client = new LanguageClient(
    "hair",
    "hairc lsp",
    { command, args },
    { documentSelector: [{ scheme: "file", language: "hair" }] }
  );
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
