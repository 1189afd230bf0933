//! `imutraj-stream`: check, count or copy a stream with the shared reader and writer, or
//! export it to CSV or a MATLAB MAT-file (the library, `imutraj_stream`, does the work).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use imutraj_stream::CsvOptions;

/// Check, count or copy an imutraj NDJSON stream (one sample per line), or export it.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Parse every record and write it back unchanged (the identity filter).
    Cat {
        /// Input stream (default: standard input).
        input: Option<PathBuf>,
    },
    /// Print the number of records and the time span.
    Count {
        /// Input stream (default: standard input).
        input: Option<PathBuf>,
    },
    /// Write the stream as CSV: a header row, then one row a record, in input order.
    ///
    /// Columns are every record's fields flattened (first-seen order): a 3-vector `p`
    /// gives `p_x,p_y,p_z`, a quaternion (`q` or a name ending in `_q`) `q_w,q_x,q_y,q_z`,
    /// other arrays `a_1..a_n`, an object member `m_<key>` (`markers_O_x`). Numbers keep
    /// their exact input text; null and absent values are empty cells (or --na).
    ToCsv {
        /// Input stream (default: standard input, copied to a temporary file for the second pass).
        input: Option<PathBuf>,
        /// Write only these fields or columns, in this order (e.g. `t,pos_opt,q_w`).
        #[arg(long, value_delimiter = ',', value_name = "A,B,...")]
        fields: Option<Vec<String>>,
        /// Cell separator: `,`, `;` or `tab`.
        #[arg(long, default_value = ",", value_parser = parse_delimiter, value_name = ",|;|tab")]
        delimiter: u8,
        /// Text written for a null or absent value.
        #[arg(long, default_value = "", value_name = "NA")]
        na: String,
    },
    /// Write the stream as a MATLAB level-5 MAT-file, one variable per CSV column.
    ///
    /// Numeric and boolean columns become N×1 double arrays (NaN for null or absent,
    /// true/false as 1/0); a column with any string becomes an N×1 cell array of char
    /// rows. Variable names are the CSV column names made MATLAB identifiers.
    ToMat {
        /// Input stream (default: standard input).
        input: Option<PathBuf>,
        /// The MAT-file to write (written only when the whole stream was read).
        #[arg(long, value_name = "FILE.mat")]
        out: PathBuf,
        /// Write only these fields or columns, in this order.
        #[arg(long, value_delimiter = ',', value_name = "A,B,...")]
        fields: Option<Vec<String>>,
    },
}

fn parse_delimiter(s: &str) -> Result<u8, String> {
    match s {
        "," => Ok(b','),
        ";" => Ok(b';'),
        "tab" | "\t" => Ok(b'\t'),
        _ => Err("expected `,`, `;` or `tab`".into()),
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    imutraj_core::cli::run("imutraj-stream", || match args.cmd {
        Cmd::Cat { input } => imutraj_core::stream_tool::cat(input.as_deref()),
        Cmd::Count { input } => imutraj_core::stream_tool::count(input.as_deref()),
        Cmd::ToCsv { input, fields, delimiter, na } => {
            imutraj_stream::to_csv(input.as_deref(), &CsvOptions { fields, delimiter, na })
        }
        Cmd::ToMat { input, out, fields } => {
            imutraj_stream::to_mat(input.as_deref(), &out, fields.as_deref())
        }
    })
}
