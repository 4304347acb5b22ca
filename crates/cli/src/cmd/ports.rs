//! `phalanx ports`: the serial ports of this machine.

use anyhow::Result;
use serialport::SerialPortType;

/// List the serial ports of this machine.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  phalanx ports\n  phalanx ports --json")]
pub(crate) struct Args {}

/// Runs `phalanx ports`.
pub(crate) fn run(_args: &Args, json: bool) -> Result<()> {
    let ports = phalanx::io::ports()?;
    let rows: Vec<(String, String)> = ports
        .iter()
        .map(|p| (p.port_name.clone(), describe(&p.port_type)))
        .collect();
    if json {
        let list: Vec<serde_json::Value> = rows
            .iter()
            .map(|(name, what)| serde_json::json!({ "port": name, "device": what }))
            .collect();
        println!("{}", serde_json::Value::Array(list));
    } else if rows.is_empty() {
        println!(
            "no serial ports found (is the glove plugged in? on Linux, is your user in the dialout group?)"
        );
    } else {
        for (name, what) in rows {
            println!("{name}\t{what}");
        }
    }
    Ok(())
}

fn describe(t: &SerialPortType) -> String {
    match t {
        SerialPortType::UsbPort(u) => {
            let mut s = format!("USB {:04x}:{:04x}", u.vid, u.pid);
            for part in [&u.manufacturer, &u.product, &u.serial_number]
                .into_iter()
                .flatten()
            {
                s.push(' ');
                s.push_str(part);
            }
            s
        }
        SerialPortType::PciPort => "PCI".into(),
        SerialPortType::BluetoothPort => "Bluetooth".into(),
        SerialPortType::Unknown => "unknown".into(),
    }
}
